"""Probe the Panda bridge at the protocol level: one Zenoh get of its state under a short deadline.

The bridge answers a get on ``<prefix>/state`` with its newest state (drivers/panda/keys.py);
the probe reports its sequence number and robot mode, or which part did not answer.
"""

import threading

from config.schema import CellConfig
from drivers.inventory.types import Finding

PROBE_TIMEOUT_S = 1.0  # a Zenoh session needs a few hundred ms to open and route a get


def panda_bridge_finding(config: CellConfig, timeout_s: float = PROBE_TIMEOUT_S) -> Finding:
    import zenoh  # late: doctor without a bridge configured never loads zenoh

    from drivers.panda.keys import key
    from drivers.panda.messages import decode_state
    from drivers.zenoh_config import TlsFiles, peer_config

    c, name = config.panda, "panda bridge"
    fix = (f"start the bridge on the Panda's real-time host (`cell bridge panda --backend libfranka --endpoint "
           f"{c.bridge_endpoint}`), check panda.bridge_endpoint, panda.key_prefix and the TLS files")
    try:
        session = zenoh.open(peer_config(connect=[c.bridge_endpoint], lease_s=c.link_lease_s,
                                         tls=TlsFiles(c.tls_root_ca, c.tls_certificate, c.tls_private_key)))
    except zenoh.ZError as exc:
        return Finding(name, False, f"cannot open a Zenoh session towards {c.bridge_endpoint}: {exc}", fix)
    replies, done = [], threading.Event()
    try:
        session.get(key(c.key_prefix, "state"),
                    zenoh.handlers.Callback(replies.append, done.set), timeout=timeout_s)
        done.wait(timeout_s + 0.5)
        oks = [r.ok for r in replies if r.ok is not None]
    finally:
        session.close()
    if not oks:
        return Finding(name, False, f"no state from {key(c.key_prefix, 'state')} on {c.bridge_endpoint} within "
                       f"{timeout_s} s", fix)
    try:
        state = decode_state(oks[0].payload.to_bytes())
    except (ValueError, KeyError) as exc:
        return Finding(name, False, f"the state on {c.bridge_endpoint} does not decode ({exc})",
                       "run the bridge from the same version of this software as the supervisor")
    return Finding(name, True, f"{c.bridge_endpoint} state seq {state.seq}, robot mode {state.mode_name}")
