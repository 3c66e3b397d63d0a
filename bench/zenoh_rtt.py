"""``cell bench zenoh_rtt``: the Zenoh state round trip to the Panda bridge.

One round trip = a ``get`` on ``<prefix>/state`` from a supervisor-side session until
the bridge's reply (the newest 384-byte state) has arrived, over real Zenoh sessions
on TCP loopback, peer to peer. Without ``endpoint`` a sim bridge process is started
for the measurement and ended afterwards. ``--baseline`` first measures the bare transport
in the same run: a raw Zenoh queryable in a child process answering every get with a
384-byte payload (no bridge code), the same client loop; the result then has the ratio.
"""

import argparse
import json
import os
import threading
import time

import numpy as np
import zenoh

from core.errors import DeviceTimeout
from drivers.panda import decode_state, key
from drivers.zenoh_config import peer_config
from sim_fakes.panda import SimBridgeProcess

WARMUP = 50  # first queries pay for route set-up
BRIDGE_START_TIMEOUT_S = 30.0


def measure_state_rtt(samples: int, *, endpoint: str | None = None, key_prefix: str = "cell/panda") -> dict:
    """p50/p99 (ms) of ``samples`` state round trips; starts a sim bridge if no ``endpoint``."""
    if samples < 1:
        raise ValueError(f"samples={samples}: measure at least one round trip")
    if endpoint is not None:
        return _measure(endpoint, key_prefix, samples)
    with SimBridgeProcess(max_seconds=BRIDGE_START_TIMEOUT_S + 60.0) as bridge:
        return _measure(bridge.endpoint, bridge.key_prefix, samples)


def _measure(endpoint: str, prefix: str, samples: int, *, decode: bool = True) -> dict:
    with zenoh.open(peer_config(connect=[endpoint])) as session:
        _wait_for_bridge(session, prefix)
        state_key = key(prefix, "state")
        rtts = []
        for i in range(WARMUP + samples):
            t0 = time.perf_counter_ns()
            reply = session.get(state_key, timeout=1.0).recv()
            t1 = time.perf_counter_ns()
            if reply.ok is None:
                raise DeviceTimeout(f"state query {i} to {endpoint} failed: {reply.err.payload.to_string()}")
            if i >= WARMUP:
                rtts.append((t1 - t0) / 1e6)
        if decode:
            decode_state(reply.ok.payload.to_bytes())  # the reply really is a state
    a = np.array(rtts)
    return {"p50_ms": float(np.percentile(a, 50)), "p99_ms": float(np.percentile(a, 99)),
            "max_ms": float(a.max()), "samples": samples, "endpoint": endpoint}


def _raw_queryable(endpoint: str, key_expr: str, ready, stop) -> None:
    """Child process: the bare transport, a queryable that answers with a constant state-sized payload."""
    payload = bytes(384)
    with zenoh.open(peer_config(listen=[endpoint])) as session:
        queryable = session.declare_queryable(key_expr, lambda query: query.reply(key_expr, payload))
        token = session.liveliness().declare_token(key_expr.rsplit("/", 1)[0] + "/alive")
        ready.set()
        stop.wait(120.0)
        token.undeclare()
        queryable.undeclare()


def measure_raw_rtt(samples: int) -> dict:
    """The same round trip against a bare queryable (the baseline of the bridge's state get)."""
    import multiprocessing

    from sim_fakes.panda.bridge_process import free_tcp_endpoint, unique_prefix

    ctx = multiprocessing.get_context("spawn")
    endpoint, prefix = free_tcp_endpoint(), unique_prefix("bench/raw")
    ready, stop = ctx.Event(), ctx.Event()
    child = ctx.Process(target=_raw_queryable, args=(endpoint, key(prefix, "state"), ready, stop), daemon=True)
    child.start()
    try:
        if not ready.wait(BRIDGE_START_TIMEOUT_S):
            raise DeviceTimeout(f"the raw queryable did not start within {BRIDGE_START_TIMEOUT_S} s")
        return _measure(endpoint, prefix, samples, decode=False)
    finally:
        stop.set()
        child.join(5.0)
        if child.is_alive():
            child.kill()


def _wait_for_bridge(session: zenoh.Session, prefix: str) -> None:
    """Block until the bridge's liveliness token is seen (the bridge declares it last)."""
    seen = threading.Event()

    def on_token(sample: zenoh.Sample) -> None:
        if sample.kind == zenoh.SampleKind.PUT:
            seen.set()

    with session.liveliness().declare_subscriber(key(prefix, "alive"), on_token, history=True):
        if not seen.wait(BRIDGE_START_TIMEOUT_S):
            raise DeviceTimeout(f"no Panda bridge appeared under {prefix} within {BRIDGE_START_TIMEOUT_S} s")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="cell bench zenoh_rtt", description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=2000)
    parser.add_argument("--endpoint", default=None, help="a running bridge (default: start a sim bridge)")
    parser.add_argument("--key-prefix", default="cell/panda")
    parser.add_argument("--baseline", action="store_true", help="also measure a raw Zenoh queryable; report the ratio")
    parser.add_argument("--json", default=None, help="also write the result to this file")
    args = parser.parse_args(argv)
    result = measure_state_rtt(args.samples, endpoint=args.endpoint, key_prefix=args.key_prefix)
    if args.baseline:
        raw = measure_raw_rtt(args.samples)
        result = {"bridge": result, "raw_zenoh": raw, "p99_ratio": result["p99_ms"] / raw["p99_ms"],
                  "p50_ratio": result["p50_ms"] / raw["p50_ms"], "load_average": os.getloadavg()}
    text = json.dumps(result, indent=2)
    print(text)
    if args.json:
        with open(args.json, "w") as f:
            f.write(text + "\n")
    return 0
