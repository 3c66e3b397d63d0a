"""Operating the cell from anywhere: where the supervisor serves its status and commands over
Zenoh, with which TLS files and access-control roles, and whether a run writes its rerun
recording (docs/operating.md)."""

from typing import Annotated

from pydantic import Field, PositiveFloat, model_validator

from config.base import Section

CellId = Annotated[str, Field(pattern=r"^[A-Za-z0-9_-]+$")]
CommonName = Annotated[str, Field(min_length=1, pattern=r"^[^,\"\\]+$")]


class OperatingConfig(Section):
    """The supervisor's operating session: status, commands and device liveliness on ``cell/<id>/...``.

    ``listen`` endpoints are Zenoh locators (``tcp/HOST:PORT`` on a trusted network or for the
    simulated cell, ``tls/HOST:PORT`` with mutual TLS everywhere else). With TLS the shipped
    access-control profile ``acl_file`` applies: certificates whose common name is in
    ``operators`` may send commands, those in ``viewers`` may only watch, any other is refused.
    """

    enabled: bool = False  # opt-in: a session that listens on the network is asked for explicitly
    cell_id: CellId | None = None  # None: the config's `name`
    listen: Annotated[list[str], Field(min_length=1)] = ["tcp/127.0.0.1:7460"]
    # What `cell status` and the other client commands dial by default (None: the first listen endpoint).
    connect: str | None = None
    tls_root_ca: str = ""  # PEM paths; with a certificate the session demands client certificates (mTLS)
    tls_certificate: str = ""
    tls_private_key: str = ""
    acl_file: str = "zenoh/acl.json5"  # relative to the config package, or absolute
    operators: list[CommonName] = ["operator"]  # certificate common names allowed to send commands
    viewers: list[CommonName] = ["viewer"]  # certificate common names allowed to watch only
    health_period_s: PositiveFloat = 0.25  # how often device health (and its liveliness tokens) is sampled
    record: bool = True  # write run.rrd (rerun) into the run directory when the run ends

    @model_validator(mode="after")
    def _tls_consistent(self):
        tls_endpoints = [e for e in self.listen if e.startswith("tls/")]
        if tls_endpoints and not (self.tls_certificate and self.tls_private_key and self.tls_root_ca):
            raise ValueError(f"listen {tls_endpoints} needs tls_certificate, tls_private_key and tls_root_ca "
                             "(mutual TLS: the access control knows operators by their certificates); "
                             "make them with `cell certs`")
        if self.tls_certificate and len(tls_endpoints) != len(self.listen):
            plain = [e for e in self.listen if not e.startswith("tls/")]
            raise ValueError(f"listen {plain}: with TLS files set every endpoint must be tls/HOST:PORT, "
                             "otherwise that endpoint bypasses the certificates and the access control")
        both = set(self.operators) & set(self.viewers)
        if both:
            raise ValueError(f"{sorted(both)} is both an operator and a viewer; give each common name one role")
        return self

    @property
    def tls(self) -> bool:
        return bool(self.tls_certificate)

    def client_endpoint(self) -> str:
        """What a client on this host dials: ``connect``, else the first listen endpoint (0.0.0.0 -> loopback)."""
        if self.connect:
            return self.connect
        endpoint = self.listen[0]
        return endpoint.replace("0.0.0.0", "127.0.0.1" if endpoint.startswith("tcp/") else "localhost")
