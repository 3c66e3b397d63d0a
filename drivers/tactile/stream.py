"""Template-method base of the streaming tactile drivers (XELA, Contactile).

The base owns the connection state, the reader thread, the baseline and the
staleness rule; a driver implements only its transport:

- ``_open_transport()`` / ``_close_transport()``: open and release the port;
- ``_start_stream()`` / ``_stop_stream()``: device commands (default: none);
- ``_read_sample(timeout_s)``: one decoded ``RawSample`` or ``None``; raise
  ``DeviceError`` when the link is gone, count bad input in ``self.counters``;
- ``_device_bias(timeout_s)``: the device's own zeroing, if it has one.

``start()`` takes the first baseline (the cell's rule: sensors start unloaded),
so ``latest()`` only ever returns normalised frames. After a disconnect the next
``latest()`` raises ``DeviceError``; ``reconnect()`` reopens the port and, when
the sensor was streaming, restarts it with a fresh baseline.
"""

import queue
import time
from abc import abstractmethod

from config.hand_geometry import taxel_layout
from config.schema import FingerGeometry, TactileSensorConfig
from core.errors import DeviceError, DeviceTimeout
from drivers.interfaces import Health, TactileFrame, TactileSensor
from drivers.tactile.reader import FrameCounters, Normaliser, RawSample, TactileReader

# The health watch calls a stream stale past this (s) at least: a fault worth holding the cell for,
# not one late frame (a guarded touch has its own, tighter check per cycle).
HEALTH_STALE_MIN_S = 0.8  # a phase computing in C extensions can hold the interpreter ~0.4 s
STALE_PERIODS = 10  # latest() default: frames older than this many periods are stale
MIN_STALE_S = 0.05


class StreamingTactileSensor(TactileSensor):
    """A taxel array read by a background thread; ``normaliser`` comes from perception."""

    units: str = "counts"  # device units of RawSample.values: 'counts' or 'newton'

    def __init__(self, config: TactileSensorConfig, finger: FingerGeometry, normaliser: Normaliser, *,
                 capacity: int = 256, stale_after_s: float | None = None):
        super().__init__(config.name)
        self.config = config
        self.layout = taxel_layout(config, finger)
        self.normaliser = normaliser
        self.counters = FrameCounters()
        self.capacity = capacity
        self.rate_hz = float(config.rate_hz)
        self._stale_after_s = stale_after_s
        self._reader: TactileReader | None = None
        self._streaming_wanted = False  # survives a disconnect, so reconnect() knows to restart

    # --- hooks ----------------------------------------------------------------------

    @abstractmethod
    def _open_transport(self) -> None: ...

    @abstractmethod
    def _close_transport(self) -> None: ...

    @abstractmethod
    def _read_sample(self, timeout_s: float) -> RawSample | None: ...

    def _start_stream(self) -> None:
        """Send whatever makes the device stream (default: it always streams)."""

    def _stop_stream(self) -> None:
        """Send whatever stops the device (default: nothing)."""

    def _device_bias(self, timeout_s: float) -> None:
        """Zero the device itself before the software baseline (default: no such command)."""

    # --- Device ---------------------------------------------------------------------

    def _connect(self) -> None:
        self._open_transport()

    def _close(self) -> None:
        self._stop_reader()
        try:
            self._stop_stream()
        except DeviceError:
            pass  # the link may already be gone; closing must still release the port
        self._close_transport()

    def _health(self) -> Health:
        counters = self.counters.snapshot()
        reader = self._reader
        if reader is None:
            return Health(ok=True, state="idle", counters=counters)
        if reader.error is not None:
            return Health(ok=False, state="disconnected", detail=f"{reader.error}; call reconnect()", counters=counters)
        if not self.normaliser.fitted:
            return Health(ok=True, state="baseline", detail="taking the baseline", counters=counters)
        newest_ns = reader.newest_t_ns  # not recent(): the watch asks 20 times a second, the ring is long
        age_s = None if newest_ns is None else (time.monotonic_ns() - newest_ns) / 1e9
        limit_s = max(self.stale_after_s, self.config.stale_periods / self.rate_hz, HEALTH_STALE_MIN_S)
        if age_s is not None and age_s > limit_s:  # a frozen stream is a fault, not an idle one
            return Health(ok=False, state="stale", detail=f"newest frame {age_s * 1e3:.0f} ms old (limit "
                          f"{limit_s * 1e3:.0f} ms); check the sensor link, then reconnect()", counters=counters)
        return Health(ok=True, state="streaming", counters=counters)

    # --- TactileSensor --------------------------------------------------------------

    @property
    def stale_after_s(self) -> float:
        if self._stale_after_s is not None:
            return self._stale_after_s
        return max(MIN_STALE_S, STALE_PERIODS / self.rate_hz)

    @property
    def reader(self) -> TactileReader | None:
        return self._reader

    def start(self) -> None:
        """Stream and take the first baseline; blocks for ``baseline_samples`` samples."""
        self.require_connected()
        if self._reader is not None and self._reader.alive:
            return
        self._streaming_wanted = True
        self._start_stream()
        self._reader = TactileReader(self.name, self._read_sample, self.normaliser, self.counters,
                                     rate_hz=self.rate_hz, capacity=self.capacity)
        self._reader.start()
        samples = self.config.baseline_samples
        self.bias(samples=samples, timeout_s=max(2.0, 3.0 * samples / self.rate_hz))

    def stop(self) -> None:
        self._streaming_wanted = False
        self._stop_reader()
        if self.connected:
            self._stop_stream()

    def _stop_reader(self) -> None:
        if self._reader is not None:
            self._reader.stop()
            self._reader = None

    def bias(self, *, samples: int = 100, timeout_s: float = 2.0) -> None:
        """Zero the device (when it can) and take the software baseline over ``samples`` readings."""
        reader = self._running_reader()
        self._device_bias(timeout_s)
        reader.take_baseline(samples, timeout_s)

    def latest(self, max_age_s: float | None = None) -> TactileFrame:
        """Newest frame; ``max_age_s`` None means ``stale_after_s`` (10 periods, >= 50 ms)."""
        return self._running_reader().latest(self.stale_after_s if max_age_s is None else max_age_s)

    def subscribe(self, maxsize: int = 1024) -> queue.Queue:
        """A queue receiving every new frame (for contact monitors)."""
        return self._running_reader().subscribe(maxsize)

    def reconnect(self) -> None:
        """Reopen the port after a disconnect; restarts streaming (new baseline) if it was on."""
        self.close()  # stops the reader and releases the port; safe on a dead link
        self.connect()
        if self._streaming_wanted:
            self.start()

    def _running_reader(self) -> TactileReader:
        self.require_connected()
        if self._reader is None:
            raise DeviceTimeout(f"{self.name}: not streaming; call start() first")
        return self._reader
