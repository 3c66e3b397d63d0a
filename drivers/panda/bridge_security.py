"""Who may reach and command the Panda bridge.

- The bridge listens on loopback by default. Listening on any other address needs TLS with
  client certificates (mutual TLS: ``panda.tls_root_ca``, ``tls_certificate``,
  ``tls_private_key``) and then only the supervisor may command it: an access-control list
  lets sessions whose certificate's common name is ``panda.supervisor_cert_cn`` use the
  bridge's keys, and denies everything to everyone else. Otherwise it refuses to start,
  saying how to make the certificates (docs/safety.md).
- On loopback with TLS configured, the same ACL applies.
"""

import ipaddress
import json
from pathlib import Path

from core.errors import ConfigError
from drivers.zenoh_config import TlsFiles

# Every Zenoh message kind an ACL rule can name (zenoh 1.x).
ACL_MESSAGES = ("put", "delete", "declare_subscriber", "query", "reply", "declare_queryable",
                "liveliness_token", "declare_liveliness_subscriber", "liveliness_query")

CERT_HINT = """make a CA, a bridge certificate and a supervisor client certificate, e.g.:
  openssl req -x509 -newkey rsa:2048 -nodes -keyout ca.key -out ca.pem -days 3650 -subj /CN=cell-ca
  openssl req -newkey rsa:2048 -nodes -keyout bridge.key -out bridge.csr -subj /CN=panda-bridge
  echo "subjectAltName=DNS:<bridge host name>,IP:<bridge address>" > bridge.ext
  openssl x509 -req -in bridge.csr -CA ca.pem -CAkey ca.key -CAcreateserial -out bridge.pem -days 3650 -extfile bridge.ext
  openssl req -newkey rsa:2048 -nodes -keyout supervisor.key -out supervisor.csr -subj /CN={cn}
  openssl x509 -req -in supervisor.csr -CA ca.pem -CAkey ca.key -CAcreateserial -out supervisor.pem -days 3650
then on the bridge host set panda.tls_root_ca: ca.pem, panda.tls_certificate: bridge.pem,
panda.tls_private_key: bridge.key (the supervisor host: its own supervisor.pem/.key and ca.pem),
panda.supervisor_cert_cn: {cn}, and listen on tls/<address>:<port> (docs/safety.md)"""


def endpoint_host(endpoint: str) -> tuple[str, str]:
    """(protocol, host) of a Zenoh endpoint such as ``tcp/127.0.0.1:7447`` or ``tls/[::1]:7447``."""
    proto, sep, rest = endpoint.partition("/")
    if not sep or ":" not in rest:
        raise ConfigError(f"Zenoh endpoint {endpoint!r}: expected PROTOCOL/HOST:PORT, e.g. tcp/127.0.0.1:7447")
    host = rest.split("#", 1)[0].rsplit(":", 1)[0].strip("[]")
    return proto, host


def is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:  # a host name: it may resolve to anything, so it is not loopback
        return False


def check_listen_policy(endpoint: str, tls: TlsFiles | None, supervisor_cn: str) -> bool:
    """Refuse (ConfigError) a listen endpoint the policy forbids; True when the ACL must be on."""
    proto, host = endpoint_host(endpoint)
    tls_files = tls if tls is not None and any((tls.root_ca, tls.certificate, tls.private_key)) else None
    if is_loopback(host):
        return tls_files is not None and proto == "tls"
    missing = [] if proto == "tls" else [f"a tls/ endpoint (got {proto}/)"]
    for field, value in (("panda.tls_root_ca", tls_files and tls_files.root_ca),
                         ("panda.tls_certificate", tls_files and tls_files.certificate),
                         ("panda.tls_private_key", tls_files and tls_files.private_key)):
        if not value:
            missing.append(field)
        elif not Path(value).is_file():
            missing.append(f"{field} (file {value!r} does not exist)")
    if not supervisor_cn:
        missing.append("panda.supervisor_cert_cn")
    if missing:
        raise ConfigError(f"the Panda bridge refuses to listen on {endpoint}: beyond loopback it needs mutual TLS "
                          f"and the supervisor's certificate name; missing: {', '.join(missing)}. To fix: "
                          + CERT_HINT.format(cn=supervisor_cn or "supervisor"))
    return True


def access_control(key_prefix: str, supervisor_cn: str) -> str:
    """The ACL (JSON5 for ``access_control``): the supervisor's certificate may use every key under
    ``key_prefix``, both ways; any other session is denied everything."""
    keys = [f"{key_prefix.rstrip('/')}/**"]
    return json.dumps({
        "enabled": True, "default_permission": "deny",
        "rules": [{"id": "supervisor_all", "messages": list(ACL_MESSAGES), "flows": ["ingress", "egress"],
                   "permission": "allow", "key_exprs": keys}],
        "subjects": [{"id": "supervisor", "cert_common_names": [supervisor_cn]}],
        "policies": [{"rules": ["supervisor_all"], "subjects": ["supervisor"]}],
    })
