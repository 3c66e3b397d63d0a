"""A fake xela_server on 127.0.0.1 (websockets' sync server): one JSON message per sample.

Messages follow the vendor server's shape (see ``drivers.tactile.xela.tables``): a
"Welcome" first, then per sample {"message": n, "time": s, "sensors": 1,
"<key>": {"sensor", "model", "taxels", "data": "hhhh,..."}} with the same raw
counts as the CAN fakes. ``inject(kind)`` spoils the next message: bad_json
(cut in half), wrong_count (three values short), bad_hex (a non-hex value).
``drop_clients()`` closes every connection, as a server restart does.
"""

import json
import threading
import time

from websockets.exceptions import ConnectionClosed
from websockets.sync.server import serve

from config.schema import TactileSensorConfig
from sim_fakes.tactile.xela import XelaSignal, _Faults
from sim_fakes.tactile.force_sources import ForceSource

SERVER_FAULTS = ("bad_json", "wrong_count", "bad_hex")


class FakeXelaServer:
    """A fake xela_server on 127.0.0.1: one JSON message per sample to every client."""

    def __init__(self, config: TactileSensorConfig, source: ForceSource, *, key: str = "1", seed: int = 0,
                 model: str = "uSPa46", host: str = "127.0.0.1", port: int = 0):
        self.signal = XelaSignal(config, source, seed=seed)
        self.key, self.model, self.period_s = key, model, 1.0 / config.rate_hz
        self.seq = 0
        self._faults = _Faults(SERVER_FAULTS)
        self._stop = threading.Event()
        self._clients: list = []
        self._server = serve(self._handle, host, port, close_timeout=1.0)
        self.url = f"ws://{host}:{self._server.socket.getsockname()[1]}"
        self._thread = threading.Thread(target=self._server.serve_forever, name="fake-xela-server", daemon=True)

    def inject(self, kind: str, count: int = 1) -> None:
        self._faults.add(kind, count)

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._server.shutdown()
        self._thread.join(2.0)

    def drop_clients(self) -> None:
        """Close every client connection (the server process restarted)."""
        for ws in list(self._clients):
            ws.close()

    def message(self) -> str:
        counts = self.signal.counts()
        self.seq += 1
        tokens = [f"{v:04X}" for v in counts.ravel()]
        fault = self._faults.next()
        if fault == "bad_hex":
            tokens[4] = "ZZZZ"
        if fault == "wrong_count":
            tokens = tokens[:-3]
        body = {"message": self.seq, "time": time.time(), "sensors": 1,
                self.key: {"sensor": self.key, "model": self.model, "taxels": self.signal.count,
                           "data": ",".join(tokens)}}
        text = json.dumps(body)
        return text[: len(text) // 2] if fault == "bad_json" else text

    def _handle(self, ws) -> None:
        self._clients.append(ws)
        try:
            ws.send(json.dumps({"message": "Welcome", "time": time.time()}))
            next_t = time.monotonic()
            while not self._stop.wait(max(0.0, next_t - time.monotonic())):
                next_t += self.period_s
                ws.send(self.message())
        except ConnectionClosed:
            pass
        finally:
            self._clients.remove(ws)
