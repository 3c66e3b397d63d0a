"""The cell's certificates (``cell certs``): one cell CA, and certificates signed by it for the
supervisor, the Panda bridge, each operator and each viewer, made with the openssl command line.

The common name (CN) of a station's certificate is its identity in the access control
(config/zenoh/acl.json5): operators' CNs go in ``operating.operators``, viewers' in
``operating.viewers``. Every certificate carries the hosts given as subject alternative names,
because the connecting side checks the listener's name (``verify_name_on_connect``).
"""

import ipaddress
import shutil
import subprocess
from dataclasses import dataclass, field
from pathlib import Path

from core.errors import CellError, ConfigError

OPENSSL_TIMEOUT_S = 30.0


@dataclass
class CellCerts:
    """What ``make_cell_certs`` wrote: PEM paths by role and name (``{role: {name: (cert, key)}}``)."""

    directory: Path
    ca: Path
    issued: dict[str, dict[str, tuple[Path, Path]]] = field(default_factory=dict)

    def pair(self, role: str, name: str) -> tuple[Path, Path]:
        return self.issued[role][name]


def _openssl(*args: str, cwd: Path) -> None:
    if shutil.which("openssl") is None:
        raise CellError("`cell certs` needs the openssl command; install it (Debian: apt-get install openssl)")
    try:
        done = subprocess.run(["openssl", *args], cwd=cwd, capture_output=True, text=True, timeout=OPENSSL_TIMEOUT_S)
    except subprocess.TimeoutExpired as exc:
        raise CellError(f"openssl {args[0]} did not finish within {OPENSSL_TIMEOUT_S} s") from exc
    if done.returncode != 0:
        raise CellError(f"openssl {' '.join(args[:2])} failed: {done.stderr.strip()[-400:]}")


def _san(hosts: list[str]) -> str:
    entries = []
    for host in hosts:
        try:
            ipaddress.ip_address(host)
            entries.append(f"IP:{host}")
        except ValueError:
            entries.append(f"DNS:{host}")
    return ",".join(entries)


def _check_name(role: str, name: str) -> None:
    if not name or not all(ch.isalnum() or ch in "-_." for ch in name):
        raise ConfigError(f"--{role}s: {name!r} is not a usable common name; use letters, digits, '-', '_' or '.'")


def make_cell_certs(out: Path, *, cell_id: str, operators: list[str], viewers: list[str], hosts: list[str],
                    days: int = 365, force: bool = False) -> CellCerts:
    """Write ``ca.pem``/``ca.key`` and ``<role>-<name>.pem``/``.key`` under ``out``; keys are mode 0600."""
    out = Path(out)
    if (out / "ca.key").exists() and not force:
        raise ConfigError(f"--out {out} already holds a cell CA (ca.key); pass --force to replace it, which "
                          "invalidates every certificate it signed")
    overlap = set(operators) & set(viewers) | (set(operators) | set(viewers)) & {"supervisor", "bridge"}
    if overlap:
        raise ConfigError(f"{sorted(overlap)}: a station name must be unique and not 'supervisor' or 'bridge' "
                          "(those are the cell's own certificates); give each name one role")
    roles = {"supervisor": ["supervisor"], "bridge": ["bridge"], "operator": list(operators), "viewer": list(viewers)}
    for role, names in roles.items():
        for name in names:
            _check_name(role, name)
    out.mkdir(parents=True, exist_ok=True)
    _openssl("req", "-x509", "-newkey", "rsa:2048", "-nodes", "-keyout", "ca.key", "-out", "ca.pem",
             "-days", str(days), "-subj", f"/O={cell_id}/CN={cell_id}-ca", cwd=out)
    certs = CellCerts(out, out / "ca.pem")
    san = _san(hosts)
    for role, names in roles.items():
        for name in names:
            stem = role if role in ("supervisor", "bridge") else f"{role}-{name}"
            _issue(out, stem, cn=name, org=cell_id, san=san, days=days)
            certs.issued.setdefault(role, {})[name] = (out / f"{stem}.pem", out / f"{stem}.key")
    for key in out.glob("*.key"):
        key.chmod(0o600)
    for scratch in [*out.glob("*.csr"), *out.glob("*.ext"), out / "ca.srl"]:
        scratch.unlink(missing_ok=True)
    return certs


def _issue(out: Path, stem: str, *, cn: str, org: str, san: str, days: int) -> None:
    _openssl("req", "-newkey", "rsa:2048", "-nodes", "-keyout", f"{stem}.key", "-out", f"{stem}.csr",
             "-subj", f"/O={org}/CN={cn}", cwd=out)
    (out / f"{stem}.ext").write_text(f"subjectAltName={san}\nextendedKeyUsage=serverAuth,clientAuth\n")
    _openssl("x509", "-req", "-in", f"{stem}.csr", "-CA", "ca.pem", "-CAkey", "ca.key", "-CAcreateserial",
             "-out", f"{stem}.pem", "-days", str(days), "-extfile", f"{stem}.ext", cwd=out)


def config_snippet(certs: CellCerts, *, cell_id: str, listen: str) -> str:
    """The ``operating:`` YAML for the supervisor's config that uses these certificates."""
    cert, key = certs.pair("supervisor", "supervisor")
    operators = sorted(certs.issued.get("operator", {}))
    viewers = sorted(certs.issued.get("viewer", {}))
    return (f"operating:\n  enabled: true\n  cell_id: {cell_id}\n  listen: [{listen}]\n"
            f"  tls_root_ca: {certs.ca}\n  tls_certificate: {cert}\n  tls_private_key: {key}\n"
            f"  operators: {operators}\n  viewers: {viewers}\n")
