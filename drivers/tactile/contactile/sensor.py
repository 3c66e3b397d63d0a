"""Contactile PapillArray (PTS) controller over pyserial (USB CDC-ACM).

Sensor blocks map to the config's pads in order (block k -> pad k) and pillar
j to the pad's taxel j, row-major. Values are newtons along the pillar's axes;
displacements (mm) and slip flags are kept for ``latest_extras()``. A pillar
with a non-finite or implausible value (beyond 1.5x the +-4 N shear / 15 N
normal range) is marked invalid, so it reads as rest and is counted corrupt.

Commands (bias, rate, slip detection) are confirmed from the stream itself, since
PTSCOM 2.0 frames carry no rate, status or bias counter: the rate is measured from
the hub block's packet counter and timestamp, slip detection is on when the frame's
sensor slip block (type 6) says so, and a bias is done when every pillar reads
below ``BIAS_RESIDUAL_N`` in frames received after the ``z``.
"""

import threading
import time
from collections import deque
from dataclasses import dataclass

import numpy as np
import serial

from config.schema import FingerGeometry, TactileSensorConfig
from core.errors import ConfigError, DeviceError, DeviceTimeout
from drivers.serial_port import resolve_serial_port
from drivers.tactile.contactile import tables as T
from drivers.tactile.contactile.framing import ContactileFrame, FrameParser
from drivers.tactile.reader import Normaliser, RawSample
from drivers.tactile.stream import StreamingTactileSensor

READ_POLL_S = 0.01  # serial read timeout: set once (changing it reconfigures the port)
RATE_WINDOW = 9  # frames over which the device's rate is measured
# per pillar column: Fx, Fy, Fz (N) beyond 1.5x the range, Dx, Dy, Dz (mm) beyond the travel
_LIMITS = np.array([T.SHEAR_RANGE_N * T.PLAUSIBLE_MARGIN] * 2 + [T.NORMAL_RANGE_N * T.PLAUSIBLE_MARGIN]
                   + [T.DISPLACEMENT_RANGE_MM] * 3)


@dataclass(frozen=True)
class ContactileExtras:
    """What a frame carries besides forces, per taxel (N rows) or per pad (P rows).

    displacement_mm (N,3); slipping (N,) pillars in slip state SLIPPED; global_force_n (P,3)
    and global_torque_nmm (P,3) (NaN where the frame had no global block); slip_detection:
    the controller reports slip detection active on every pad.
    """

    seq: int
    displacement_mm: np.ndarray
    slipping: np.ndarray
    slip_detection: bool
    global_force_n: np.ndarray
    global_torque_nmm: np.ndarray


class ContactileSensor(StreamingTactileSensor):
    """The PapillArray controller; ``transport: serial`` in the config."""

    units = "newton"

    def __init__(self, config: TactileSensorConfig, finger: FingerGeometry, normaliser: Normaliser, *,
                 section: str = "tactile", comports=None, **kwargs):
        """``section``: the config path named in errors (e.g. ``tactile.1``); ``comports``: the port
        lister for opening by serial number (default pyserial's ``list_ports.comports``)."""
        super().__init__(config, finger, normaliser, **kwargs)
        self.section, self.comports = section, comports
        self._pad_sizes = [p.rows * p.cols for p in config.pads]
        self._pillar_bits = np.concatenate([np.arange(n) for n in self._pad_sizes])
        self._serial: serial.Serial | None = None
        self._parser = FrameParser(self.counters)
        self._pending: deque[RawSample] = deque()
        self._state = threading.Condition()
        self._frames_seen = 0  # frames accepted (commands wait on frames after their write)
        self._slip_active = False
        self._max_force_n = np.inf  # largest |pillar force| of the newest frame
        self._clock: deque[tuple[int, int]] = deque(maxlen=RATE_WINDOW)  # (counter, t_us)
        self._device_rate = 0
        self._last: ContactileFrame | None = None

    # --- transport ------------------------------------------------------------------

    def _open_transport(self) -> None:
        c = self.config
        if not c.port and not c.serial_number:
            raise ConfigError(f"tactile {self.name}: set `serial_number` (or `port`, e.g. /dev/ttyACM0)")
        path = resolve_serial_port(f"tactile {self.name}", self.section, c.port, c.serial_number,
                                   comports=self.comports)
        try:
            self._serial = serial.serial_for_url(path, baudrate=c.serial_baudrate, timeout=READ_POLL_S,
                                                 exclusive=True)
        except (serial.SerialException, OSError, ValueError) as exc:
            raise DeviceError(f"{self.name}: cannot open {path}: {exc}; check the controller is "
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
            self._track_device(frame)
        if [len(s.pillars) for s in frame.sensors[:len(self._pad_sizes)]] != self._pad_sizes:
            self.counters.reject()
            self.counters.extra["layout_mismatch"] = self.counters.extra.get("layout_mismatch", 0) + 1
            return
        pillars = np.vstack([s.pillars for s in frame.sensors[:len(self._pad_sizes)]])
        valid = (np.abs(pillars) <= _LIMITS).all(axis=1)  # NaN compares False: invalid, as intended
        if not valid.all():
            self.counters.corrupt += 1
        with self._state:
            self._last = frame
            self._max_force_n = float(np.abs(pillars[:, :3]).max()) if valid.all() else np.inf
            self._frames_seen += 1
            self._state.notify_all()
        self._pending.append(RawSample(t_ns, frame.seq, pillars[:, :3], valid))

    def _track_device(self, frame: ContactileFrame) -> None:
        """Rate (from counter and timestamp) and slip-detection state, for the commands to confirm."""
        self._slip_active = bool(frame.sensors) and all(s.slip is not None and s.slip.active for s in frame.sensors)
        if self._clock and frame.seq <= self._clock[-1][0]:
            self._clock.clear()  # counter restarted
        self._clock.append((frame.seq, frame.t_us))
        (c0, t0), (c1, t1) = self._clock[0], self._clock[-1]
        if len(self._clock) == self._clock.maxlen and t1 > t0:
            rate = T.nearest_rate((c1 - c0) * 1e6 / (t1 - t0))
            if rate != self._device_rate:
                self._device_rate = rate
                self.rate_hz = float(rate)
                if self.reader is not None:
                    self.reader.rate_hz = self.rate_hz

    def latest_extras(self) -> ContactileExtras:
        """Displacements, slip states and global force/torque of the newest frame (decoded on request)."""
        self.require_connected()
        frame = self._last
        if frame is None:
            raise DeviceTimeout(f"{self.name}: no frame yet")
        blocks = frame.sensors[:len(self._pad_sizes)]
        pillars = np.vstack([s.pillars for s in blocks])
        slipping = np.concatenate([np.zeros(len(s.pillars), bool) if s.slip_states is None
                                   else s.slip_states == T.SLIP_SLIPPED for s in blocks])
        ft = np.vstack([np.full(6, np.nan) if s.global_ft is None else s.global_ft for s in blocks])
        return ContactileExtras(frame.seq, pillars[:, 3:], slipping, self._slip_active, ft[:, :3], ft[:, 3:])

    # --- commands -------------------------------------------------------------------

    def _await(self, predicate, timeout_s: float, what: str) -> None:
        with self._state:
            if not self._state.wait_for(predicate, timeout_s):
                raise DeviceTimeout(f"{self.name}: {what} not confirmed within {timeout_s:.2f} s; "
                                    f"is the controller streaming?")

    def _device_bias(self, timeout_s: float) -> None:
        """``z``: the controller zeroes itself; done when frames after it read ~0 on every pillar."""
        self.require_connected()
        timeout_s = max(timeout_s, T.BIAS_MAX_S)
        self._await(lambda: self._frames_seen > 0, timeout_s, "first frame before the bias")
        with self._state:
            sent_at = self._frames_seen
        self._write(T.CMD_BIAS)
        try:
            self._await(lambda: self._frames_seen > sent_at + 1 and self._max_force_n < T.BIAS_RESIDUAL_N,
                        timeout_s, "bias")
        except DeviceTimeout as exc:
            raise DeviceTimeout(f"{exc} (a pillar still reads {self._max_force_n:.2f} N, the residual "
                                f"allowed is {T.BIAS_RESIDUAL_N} N): unload the finger and bias again") from None

    def set_rate(self, rate_hz: int, *, timeout_s: float = 0.5) -> None:
        """Sample rate: one of 100, 250, 500, 1000 Hz."""
        if rate_hz not in T.RATES_HZ:
            raise ConfigError(f"{self.name}: rate {rate_hz} Hz not available; use one of {T.RATES_HZ}")
        self.require_connected()
        with self._state:
            self._clock.clear()  # measure the rate on frames after the command only
            self._device_rate = 0
        self._write(T.rate_command(rate_hz))
        self._await(lambda: self._device_rate == rate_hz, timeout_s, f"rate {rate_hz} Hz")

    def set_slip_detection(self, on: bool, *, timeout_s: float = 0.5) -> None:
        self.require_connected()
        self._write(T.CMD_SLIP_ON if on else T.CMD_SLIP_OFF)
        with self._state:
            sent_at = self._frames_seen
        self._await(lambda: self._frames_seen > sent_at + 1 and self._slip_active == on, timeout_s,
                    f"slip detection {'on' if on else 'off'}")

    def _start_stream(self) -> None:
        if int(self.config.rate_hz) in T.RATES_HZ:
            self._write(T.rate_command(int(self.config.rate_hz)))
