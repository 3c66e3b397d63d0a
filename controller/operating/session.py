"""Zenoh sessions of the operating layer: the supervisor's (listening, TLS and access control from
the config) and a client's (an operator's or a viewer's station, connecting with its certificate)."""

import json
import threading
from pathlib import Path

import zenoh

from config.operating import OperatingConfig
from core.errors import ConfigError, DeviceTimeout
from drivers.zenoh_config import TlsFiles, peer_config

CONFIG_DIR = Path(__file__).resolve().parents[2] / "config"


def acl_path(op: OperatingConfig) -> Path:
    path = Path(op.acl_file)
    return path if path.is_absolute() else CONFIG_DIR / path


def access_control(op: OperatingConfig) -> dict:
    """The shipped ACL profile with the config's operator and viewer common names filled in."""
    path = acl_path(op)
    if not path.is_file():
        raise ConfigError(f"operating.acl_file: {path} does not exist; point it at an ACL JSON5 file "
                          "(the shipped one is config/zenoh/acl.json5)")
    try:
        acl = json.loads(zenoh.Config.from_file(str(path)).get_json("access_control"))
    except zenoh.ZError as exc:
        raise ConfigError(f"operating.acl_file: {path} is not a Zenoh config with access_control: {exc}") from exc
    names = {"operators": op.operators, "viewers": op.viewers}
    for subject in acl.get("subjects", []):
        if subject.get("id") in names:
            subject["cert_common_names"] = list(names[subject["id"]])
    return acl


def _check_files(fields: dict[str, str]) -> None:
    for field, value in fields.items():
        if value and not Path(value).is_file():
            raise ConfigError(f"{field}: {value} does not exist; make the cell's certificates with "
                              "`cell certs --out DIR` and point the config at them")


def supervisor_config(op: OperatingConfig) -> zenoh.Config:
    """The supervisor's operating session: listens on ``op.listen``; with TLS, mutual TLS plus the ACL."""
    tls = None
    if op.tls:
        _check_files({"operating.tls_root_ca": op.tls_root_ca, "operating.tls_certificate": op.tls_certificate,
                      "operating.tls_private_key": op.tls_private_key})
        tls = TlsFiles(op.tls_root_ca, op.tls_certificate, op.tls_private_key)
    cfg = peer_config(listen=op.listen, tls=tls)
    if tls is not None:
        cfg.insert_json5("access_control", json.dumps(access_control(op)))
    return cfg


def client_config(endpoint: str, tls: TlsFiles | None = None) -> zenoh.Config:
    """A station's session: connects to ``endpoint`` only and listens nowhere."""
    if endpoint.startswith("tls/") and (tls is None or not tls.root_ca):
        raise ConfigError(f"--endpoint {endpoint} is TLS: give --ca (the cell CA) and, to be let in, "
                          "--cert/--key (an operator's or viewer's certificate from `cell certs`)")
    if tls is not None:
        _check_files({"--ca": tls.root_ca, "--cert": tls.certificate, "--key": tls.private_key})
    return peer_config(connect=[endpoint], tls=tls)


def open_client(endpoint: str, tls: TlsFiles | None = None, *, timeout_s: float = 2.0) -> zenoh.Session:
    """A connected client session; DeviceTimeout when no link comes up within ``timeout_s``."""
    session = zenoh.open(client_config(endpoint, tls))
    linked = threading.Event()
    with session.info.declare_transport_events_listener(lambda _e: linked.set(), history=True):
        if linked.wait(timeout_s):
            return session
    session.close()
    hint = (" A TLS handshake also fails like this: check that --ca is the cell's CA, that --cert/--key are a "
            "pair it signed, and that the endpoint's host is in the supervisor certificate's names."
            if endpoint.startswith("tls/") else "")
    raise DeviceTimeout(f"no supervisor reachable at {endpoint} within {timeout_s} s: is `cell run` running "
                        f"with operating.enabled, and is this its operating.listen endpoint?{hint}")
