"""A station in its own process: ``python -m tests.controller.operating_station ENDPOINT CELL [CA CERT KEY]``.

Reads ``WORD TIMEOUT_S`` lines from stdin, sends each as a command over Zenoh with the real
client (controller.operating.CellClient) and prints one JSON line per reply (or per error).
Ends when stdin closes, or on its own after 120 s (a test that died must not leave it behind).
"""

import json
import sys
import threading

from controller.operating import CellClient
from drivers.zenoh_config import TlsFiles


def main(argv) -> int:
    endpoint, cell_id = argv[:2]
    tls = TlsFiles(*argv[2:5]) if len(argv) >= 5 else None
    threading.Timer(120.0, lambda: __import__("os")._exit(3)).start()
    with CellClient(endpoint, cell_id, tls) as client:
        print(json.dumps({"ready": True}), flush=True)
        for line in sys.stdin:
            word, timeout_s = line.split()
            try:
                r = client.command(word, source="station", timeout_s=float(timeout_s))
                out = {"command": r.command, "accepted": r.accepted, "state": r.state, "reason": r.reason,
                       "latency_s": r.latency_s}
            except Exception as exc:  # noqa: BLE001 - the test reads the error
                out = {"error": f"{type(exc).__name__}: {exc}"}
            print(json.dumps(out), flush=True)
    __import__("os")._exit(0)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
