"""XELA uSkin through the vendor's xela_server: JSON over WebSocket (websocket-client).

The server reads the CAN bus itself and sends one JSON message per sample
(keys in ``drivers.tactile.xela.tables``). The driver uses the raw ``data`` counts,
present for every model, so both XELA transports share one normalisation; the
model-specific ``calibrated`` forces are not used. ``message`` is the server's
sample counter: gaps in it count as dropped samples.
"""

import json
import time
from dataclasses import dataclass

import numpy as np
import websocket

from config.schema import FingerGeometry, TactileSensorConfig
from core.errors import DeviceError
from drivers.tactile.xela import tables as T
from drivers.tactile.reader import Normaliser, RawSample
from drivers.tactile.stream import StreamingTactileSensor


@dataclass(frozen=True)
class ServerMessage:
    """One parsed server message: ``status`` is sample | welcome | other | corrupt."""

    status: str
    seq: int = -1
    values: np.ndarray | None = None
    valid: np.ndarray | None = None
    reason: str = ""


def _hex_counts(token: str) -> float:
    """A taxel value token as counts; NaN when it is not a 16-bit hex number."""
    try:
        value = int(token, 16)
    except ValueError:
        return np.nan
    return float(value) if 0 <= value <= T.COUNTS_MAX else np.nan


def parse_server_message(text, key: str, n_taxels: int) -> ServerMessage:
    """Parse one message for sensor ``key``; never raises on bad input."""
    try:
        message = json.loads(text)
    except (ValueError, TypeError, RecursionError) as exc:
        return ServerMessage("corrupt", reason=f"not JSON: {exc}")
    if not isinstance(message, dict):
        return ServerMessage("corrupt", reason="not a JSON object")
    seq = message.get(T.KEY_MESSAGE)
    if seq == T.WELCOME:
        return ServerMessage("welcome")
    sensor = message.get(key)
    if not isinstance(sensor, dict):
        return ServerMessage("other", reason=f"no sensor {key!r} in the message")
    if not isinstance(seq, int) or isinstance(seq, bool):
        return ServerMessage("corrupt", reason=f"message number {seq!r} is not an integer")
    data = sensor.get(T.KEY_DATA)
    if sensor.get(T.KEY_TAXELS) != n_taxels or not isinstance(data, str):
        return ServerMessage("corrupt", reason=f"expected {n_taxels} taxels, got {sensor.get(T.KEY_TAXELS)!r}")
    tokens = data.split(",")
    if len(tokens) != 3 * n_taxels:
        return ServerMessage("corrupt", reason=f"expected {3 * n_taxels} values, got {len(tokens)}")
    values = np.array([_hex_counts(t) for t in tokens]).reshape(n_taxels, 3)
    return ServerMessage("sample", seq, values, np.isfinite(values).all(axis=1))


class XelaServerSensor(StreamingTactileSensor):
    """A XELA array served by xela_server; ``transport: websocket`` in the config."""

    units = "counts"

    def __init__(self, config: TactileSensorConfig, finger: FingerGeometry, normaliser: Normaliser, *,
                 connect_timeout_s: float = 2.0, **kwargs):
        super().__init__(config, finger, normaliser, **kwargs)
        self.connect_timeout_s = connect_timeout_s
        self._ws: websocket.WebSocket | None = None

    def _open_transport(self) -> None:
        url = self.config.websocket_url
        try:
            self._ws = websocket.create_connection(url, timeout=self.connect_timeout_s)
        except (OSError, websocket.WebSocketException) as exc:
            raise DeviceError(f"{self.name}: cannot reach xela_server at {url}: {exc}; start xela_server "
                              f"(it listens on port {T.SERVER_PORT}) or fix tactile.websocket_url") from exc

    def _close_transport(self) -> None:
        ws, self._ws = self._ws, None
        if ws is not None:
            try:
                ws.close(timeout=0.2)
            except (OSError, websocket.WebSocketException):
                pass

    def _read_sample(self, timeout_s: float) -> RawSample | None:
        ws = self._ws
        if ws is None:
            raise DeviceError(f"{self.name}: WebSocket closed")
        try:
            ws.settimeout(max(timeout_s, 1e-3))
            text = ws.recv()
        except websocket.WebSocketTimeoutException:
            return None
        except (OSError, websocket.WebSocketException) as exc:
            raise DeviceError(f"{self.name}: xela_server link lost: {exc}") from exc
        if not ws.connected:  # a close frame: recv() returned "" after answering it
            ws.shutdown()  # release the socket now: the server waits for our TCP close
            raise DeviceError(f"{self.name}: xela_server closed the connection")
        parsed = parse_server_message(text, self.config.server_sensor_key, self.layout.count)
        if parsed.status == "corrupt":
            self.counters.reject()
            return None
        if parsed.status != "sample":
            return None
        if not parsed.valid.all():
            self.counters.corrupt += 1  # some taxels carried unusable values; they read as rest
        return RawSample(time.monotonic_ns(), parsed.seq, parsed.values, parsed.valid)
