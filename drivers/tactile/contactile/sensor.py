"""Contactile PapillArray (PTS) controller over pyserial (USB CDC-ACM).

Sensor blocks map to the config's pads in order (block k -> pad k) and pillar
j to the pad's taxel j, row-major. Values are newtons along the pillar's axes;
displacements (mm) and slip flags are kept for ``latest_extras()``. A pillar
with a non-finite or implausible value (beyond 1.5x the +-4 N shear / 15 N
normal range) is marked invalid, so it reads as rest and is counted corrupt.

Commands (bias, rate, slip detection) are confirmed from the stream itself: the
frame header carries the rate, the slip-detection bit and a bias counter.
"""

import threading
import time
from collections import deque
from dataclasses import dataclass

import numpy as np
import serial

from config.schema import FingerGeometry, TactileSensorConfig
from core.errors import ConfigError, DeviceError, DeviceTimeout
from drivers.tactile.contactile import tables as T
from drivers.tactile.contactile.framing import ContactileFrame, FrameParser
from drivers.tactile.reader import Normaliser, RawSample
from drivers.tactile.stream import StreamingTactileSensor

READ_POLL_S = 0.01  # serial read timeout: set once (changing it reconfigures the port)
# per pillar column: Fx, Fy, Fz (N) beyond 1.5x the range, Dx, Dy, Dz (mm) beyond the travel
_LIMITS = np.array([T.SHEAR_RANGE_N * T.PLAUSIBLE_MARGIN] * 2 + [T.NORMAL_RANGE_N * T.PLAUSIBLE_MARGIN]
                   + [T.DISPLACEMENT_RANGE_MM] * 3)


@dataclass(frozen=True)
class ContactileExtras:
    """What a frame carries besides forces: displacements (N,3) mm and slipping taxels (N,)."""

    seq: int
    displacement_mm: np.ndarray
    slipping: np.ndarray
    slip_detection: bool


class ContactileSensor(StreamingTactileSensor):
    """The PapillArray controller; ``transport: serial`` in the config."""

    units = "newton"

    def __init__(self, config: TactileSensorConfig, finger: FingerGeometry, normaliser: Normaliser, **kwargs):
        super().__init__(config, finger, normaliser, **kwargs)
        self._pad_sizes = [p.rows * p.cols for p in config.pads]
        self._pillar_bits = np.concatenate([np.arange(n) for n in self._pad_sizes])
        self._serial: serial.Serial | None = None
        self._parser = FrameParser(self.counters)
        self._pending: deque[RawSample] = deque()
        self._state = threading.Condition()
        self._status = 0
        self._bias_count: int | None = None
        self._device_rate = 0
        self._last: tuple | None = None  # (seq, pillars, slip masks, status) of the newest frame

    # --- transport ------------------------------------------------------------------

    def _open_transport(self) -> None:
        if not self.config.port:
            raise ConfigError(f"tactile {self.name}: set `port` (e.g. /dev/ttyACM0)")
        try:
            self._serial = serial.serial_for_url(self.config.port, baudrate=self.config.serial_baudrate,
                                                 timeout=READ_POLL_S, exclusive=True)
        except (serial.SerialException, OSError, ValueError) as exc:
            raise DeviceError(f"{self.name}: cannot open {self.config.port}: {exc}; check the controller is "
                              f"plugged in and you are in the dialout group (cell doctor)") from exc
        self._parser = FrameParser(self.counters)
        self._pending.clear()

    def _close_transport(self) -> None:
        port, self._serial = self._serial, None
        if port is not None:
            try:
                port.close()
            except (serial.SerialException, OSError):
                pass

    def _write(self, command: bytes) -> None:
        port = self._serial
        if port is None:
            raise DeviceError(f"{self.name}: port closed; call reconnect()")
        try:
            port.write(command)
        except (serial.SerialException, OSError) as exc:
            raise DeviceError(f"{self.name}: cannot send {command!r}: {exc}") from exc

    def _read_sample(self, timeout_s: float) -> RawSample | None:
        deadline = time.monotonic() + timeout_s
        while not self._pending:
            port = self._serial
            if port is None:
                raise DeviceError(f"{self.name}: port closed")
            try:
                data = port.read(port.in_waiting or 1)
            except (serial.SerialException, OSError, TypeError) as exc:
                raise DeviceError(f"{self.name}: serial link lost: {exc}") from exc
            for frame in self._parser.feed(data):
                self._accept(frame)
            if not self._pending and time.monotonic() >= deadline:
                return None
        return self._pending.popleft()

    # --- decoding -------------------------------------------------------------------

    def _accept(self, frame: ContactileFrame) -> None:
        t_ns = time.monotonic_ns()
        with self._state:
            self._status, self._bias_count = frame.status, frame.bias_count
            if frame.rate_hz in T.RATES_HZ:
                self._device_rate = frame.rate_hz
                self.rate_hz = float(frame.rate_hz)
                if self.reader is not None:
                    self.reader.rate_hz = self.rate_hz
            self._state.notify_all()
        if [len(s.pillars) for s in frame.sensors[:len(self._pad_sizes)]] != self._pad_sizes:
            self.counters.corrupt += 1
            self.counters.extra["layout_mismatch"] = self.counters.extra.get("layout_mismatch", 0) + 1
            return
        blocks = frame.sensors[:len(self._pad_sizes)]
        pillars = np.vstack([s.pillars for s in blocks])
        valid = (np.abs(pillars) <= _LIMITS).all(axis=1)  # NaN compares False: invalid, as intended
        if not valid.all():
            self.counters.corrupt += 1
        self._last = (frame.seq, pillars, [s.slip_mask for s in blocks], frame.status)
        self._pending.append(RawSample(t_ns, frame.seq, pillars[:, :3], valid))

    def latest_extras(self) -> ContactileExtras:
        """Displacements and slip flags of the newest frame (decoded on request, not per frame)."""
        self.require_connected()
        if self._last is None:
            raise DeviceTimeout(f"{self.name}: no frame yet")
        seq, pillars, masks, status = self._last
        bits = np.repeat(masks, self._pad_sizes)
        slipping = ((bits >> self._pillar_bits) & 1).astype(bool)
        return ContactileExtras(seq, pillars[:, 3:], slipping, bool(status & T.STATUS_SLIP_DETECTION))

    # --- commands -------------------------------------------------------------------

    def _await(self, predicate, timeout_s: float, what: str) -> None:
        with self._state:
            if not self._state.wait_for(predicate, timeout_s):
                raise DeviceTimeout(f"{self.name}: {what} not confirmed within {timeout_s:.2f} s; "
                                    f"is the controller streaming?")

    def _device_bias(self, timeout_s: float) -> None:
        """``z``: the controller zeroes itself; done when its bias counter moves on."""
        self.require_connected()
        timeout_s = max(timeout_s, T.BIAS_MAX_S)
        self._await(lambda: self._bias_count is not None, timeout_s, "first frame before the bias")
        with self._state:
            before = self._bias_count
        self._write(T.CMD_BIAS)
        self._await(lambda: self._bias_count is not None and self._bias_count != before
                    and not self._status & T.STATUS_BIASING, timeout_s, "bias")

    def set_rate(self, rate_hz: int, *, timeout_s: float = 0.5) -> None:
        """Sample rate: one of 100, 250, 500, 1000 Hz."""
        if rate_hz not in T.RATES_HZ:
            raise ConfigError(f"{self.name}: rate {rate_hz} Hz not available; use one of {T.RATES_HZ}")
        self.require_connected()
        self._write(T.rate_command(rate_hz))
        self._await(lambda: self._device_rate == rate_hz, timeout_s, f"rate {rate_hz} Hz")

    def set_slip_detection(self, on: bool, *, timeout_s: float = 0.5) -> None:
        self.require_connected()
        self._write(T.CMD_SLIP_ON if on else T.CMD_SLIP_OFF)
        self._await(lambda: bool(self._status & T.STATUS_SLIP_DETECTION) == on, timeout_s,
                    f"slip detection {'on' if on else 'off'}")

    def _start_stream(self) -> None:
        if int(self.config.rate_hz) in T.RATES_HZ:
            self._write(T.rate_command(int(self.config.rate_hz)))
