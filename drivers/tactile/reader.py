"""One background reader per tactile sensor: decode, normalise, keep the newest frames.

The reader thread pulls raw samples from its driver (``read_sample``), turns
them into ``TactileFrame``s with the injected normaliser (perception owns the
algorithm; drivers never import it), keeps the last ``capacity`` frames in a
ring buffer and hands each one to its subscribers' queues. It never dies on bad
input: the driver counts what it could not decode, the reader counts what went
missing. A ``DeviceError`` from the driver (the link is gone) ends the thread
and is raised again by the next ``latest()``.

Counters (all ``int``, reported through ``health()``):
- ``frames``: frames published;
- ``corrupt``: frames or taxels rejected by the driver (checksum, truncation,
  invalid marker, NaN/out-of-range, undecodable bytes);
- ``garbage_bytes``: bytes skipped between frames while re-synchronising;
- ``dropped``: samples the device sent that never became frames and that no
  rejected input explains (sequence gaps beyond the frames refused in between,
  CAN samples missing a taxel frame that never arrived), plus frames a full
  subscriber queue refused. Only whole frames the driver refused (``rejected``,
  internal) explain a gap; a frame delivered with some invalid taxels counts as
  corrupt but stood for its own sequence number, so it explains none;
- ``late``: frames that arrived more than ``LATE_PERIODS`` sample periods after
  the previous one (the stream stalled).
"""

import queue
import threading
import time
from collections import deque
from dataclasses import dataclass, field
from typing import Callable, Protocol

import numpy as np

from core.errors import DeviceError, DeviceTimeout
from drivers.interfaces import TactileFrame

LATE_PERIODS = 2.5  # an inter-arrival gap this many periods long marks a stall
SEQ_JUMP_MAX = 1_000_000  # larger forward jumps are device restarts/wraps, not drops
REJECT_CREDIT_SAMPLES = 64  # a refused frame explains a missing sequence number among the next this many samples


@dataclass(frozen=True)
class RawSample:
    """One decoded reading: (N,3) values in sensor-local axes and device units.

    ``t_ns`` is ``time.monotonic_ns()`` when the last byte was decoded; ``seq`` the
    device's sample counter (or the driver's own when the device has none).
    """

    t_ns: int
    seq: int
    values: np.ndarray
    valid: np.ndarray


@dataclass
class FrameCounters:
    """Counters the reader and its driver share (written by the reader thread only)."""

    frames: int = 0
    corrupt: int = 0
    garbage_bytes: int = 0
    dropped: int = 0
    late: int = 0
    rejected: int = 0  # the part of ``corrupt`` that were whole frames refused (they explain sequence gaps)
    extra: dict[str, int] = field(default_factory=dict)

    def reject(self) -> None:
        """One whole frame refused (checksum, structure, ...): corrupt, and a sequence number used."""
        self.corrupt += 1
        self.rejected += 1

    def snapshot(self) -> dict[str, int]:
        return {"frames": self.frames, "corrupt": self.corrupt, "rejected": self.rejected,
                "garbage_bytes": self.garbage_bytes, "dropped": self.dropped, "late": self.late, **self.extra}


class Normaliser(Protocol):
    """What the reader needs from ``perception.tactile.normalise.TaxelNormaliser``."""

    @property
    def fitted(self) -> bool: ...

    def fit(self, samples: np.ndarray) -> None: ...

    def __call__(self, values: np.ndarray, valid: np.ndarray) -> tuple[np.ndarray, np.ndarray]: ...


@dataclass
class _BaselineRequest:
    samples: int
    collected: list = field(default_factory=list)
    done: threading.Event = field(default_factory=threading.Event)
    error: Exception | None = None


class TactileReader:
    """Owns the reader thread of one sensor; ``stop()`` ends it within ``poll_s``."""

    def __init__(self, name: str, read_sample: Callable[[float], RawSample | None], normaliser: Normaliser,
                 counters: FrameCounters, *, rate_hz: float, capacity: int = 256, poll_s: float = 0.05):
        self.name, self._read, self.normaliser, self.counters = name, read_sample, normaliser, counters
        self.rate_hz = rate_hz
        self._ring: deque[TactileFrame] = deque(maxlen=capacity)
        self._lock = threading.Lock()
        self._new_frame = threading.Condition(self._lock)
        self._subscribers: list[queue.Queue] = []
        self._baseline: _BaselineRequest | None = None
        self._stop = threading.Event()
        self._poll_s = poll_s
        self._last_seq: int | None = None
        self._last_t_ns: int | None = None
        self._rejected_seen = counters.rejected
        self._credit = self._credit_left = 0  # refused frames not yet matched with a sequence gap
        self.error: DeviceError | None = None
        self.last_decoder_error = ""
        self._thread = threading.Thread(target=self._run, name=f"tactile-{name}", daemon=True)

    @property
    def thread(self) -> threading.Thread:
        return self._thread

    def start(self) -> None:
        self._thread.start()

    def stop(self, timeout_s: float = 2.0) -> None:
        self._stop.set()
        if self._thread.is_alive() and self._thread is not threading.current_thread():
            self._thread.join(timeout_s)

    @property
    def alive(self) -> bool:
        return self._thread.is_alive()

    # --- consumers ------------------------------------------------------------------

    def latest(self, max_age_s: float) -> TactileFrame:
        """Newest frame; DeviceError after a disconnect, DeviceTimeout when none is fresh."""
        if self.error is not None:
            raise DeviceError(f"{self.error}; call reconnect()") from self.error
        with self._lock:
            frame = self._ring[-1] if self._ring else None
        if frame is None:
            raise DeviceTimeout(f"{self.name}: no frame yet (baseline pending or device silent)")
        age_s = (time.monotonic_ns() - frame.t_ns) / 1e9
        if age_s > max_age_s:
            raise DeviceTimeout(f"{self.name}: newest frame is {age_s * 1000:.1f} ms old (limit "
                                f"{max_age_s * 1000:.1f} ms); check the sensor link")
        return frame

    @property
    def newest_t_ns(self) -> int | None:
        """Monotonic time (ns) of the newest sample read, or None before the first."""
        return self._last_t_ns

    def recent(self, n: int | None = None) -> list[TactileFrame]:
        """Up to ``n`` newest frames, oldest first."""
        with self._lock:
            frames = list(self._ring)
        return frames if n is None else frames[-n:]

    def wait_frame(self, after_seq: int, timeout_s: float) -> TactileFrame | None:
        """Block until a frame newer than ``after_seq`` exists (or timeout/disconnect)."""
        with self._new_frame:
            self._new_frame.wait_for(lambda: self.error is not None or (self._ring and self._ring[-1].seq > after_seq),
                                     timeout_s)
            return self._ring[-1] if self._ring and self._ring[-1].seq > after_seq else None

    def subscribe(self, maxsize: int = 1024) -> queue.Queue:
        """A queue that receives every new frame; a full queue counts as dropped frames."""
        q: queue.Queue = queue.Queue(maxsize)
        with self._lock:
            self._subscribers.append(q)
        return q

    def unsubscribe(self, q: queue.Queue) -> None:
        with self._lock:
            if q in self._subscribers:
                self._subscribers.remove(q)

    def take_baseline(self, samples: int, timeout_s: float) -> None:
        """Fit the normaliser on the next ``samples`` raw readings (the sensor must be unloaded)."""
        request = _BaselineRequest(samples)
        self._baseline = request
        if not request.done.wait(timeout_s):
            self._baseline = None
            got = len(request.collected)
            raise DeviceTimeout(f"{self.name}: baseline got {got}/{samples} samples in {timeout_s:.2f} s; "
                                f"check the stream rate ({self.rate_hz:g} Hz) or allow more time")
        if request.error is not None:
            raise request.error

    # --- the thread -----------------------------------------------------------------

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                sample = self._read(self._poll_s)
            except DeviceError as exc:
                self._fail(exc)
                return
            except Exception as exc:  # a decoder bug must not kill the reader: count it, go on
                self.counters.reject()
                self.counters.extra["decoder_errors"] = self.counters.extra.get("decoder_errors", 0) + 1
                self.last_decoder_error = repr(exc)
                continue
            if sample is not None:
                self._handle(sample)

    def _fail(self, exc: DeviceError) -> None:
        with self._new_frame:
            self.error = exc
            self._new_frame.notify_all()
        request = self._baseline
        if request is not None:
            request.error = DeviceError(f"{self.name}: link lost while taking the baseline: {exc}")
            request.done.set()

    def _account(self, sample: RawSample) -> None:
        # Frames the driver refused since the last sample are a credit against the next gaps. A driver
        # may decode several frames per read and refuse one among them before handing any over, so the
        # refusal can be counted before the samples that precede it in the stream: the credit waits for
        # its gap (up to REJECT_CREDIT_SAMPLES samples) instead of being spent on a sample without one.
        refused = self.counters.rejected - self._rejected_seen
        self._rejected_seen = self.counters.rejected
        if refused:
            self._credit, self._credit_left = self._credit + refused, REJECT_CREDIT_SAMPLES
        if self._last_seq is not None:
            jump = sample.seq - self._last_seq
            if 1 < jump < SEQ_JUMP_MAX:
                explained = min(jump - 1, self._credit)
                self._credit -= explained
                self.counters.dropped += jump - 1 - explained
        self._credit_left -= 1
        if self._credit_left <= 0:
            self._credit = 0  # refusals no gap claimed (e.g. a false start marker inside a frame's floats)
        if self._last_t_ns is not None and sample.t_ns - self._last_t_ns > LATE_PERIODS * 1e9 / self.rate_hz:
            self.counters.late += 1
        self._last_seq, self._last_t_ns = sample.seq, sample.t_ns

    def _handle(self, sample: RawSample) -> None:
        self._account(sample)
        request = self._baseline
        if request is not None:
            request.collected.append(np.where(sample.valid[:, None], sample.values, np.nan))
            if len(request.collected) >= request.samples:
                try:
                    self.normaliser.fit(np.stack(request.collected))
                except Exception as exc:  # reported to the caller of take_baseline
                    request.error = DeviceError(f"{self.name}: baseline rejected: {exc}")
                self._baseline = None
                request.done.set()
        if not self.normaliser.fitted:
            return
        forces, normalised = self.normaliser(sample.values, sample.valid)
        frame = TactileFrame(sample.t_ns, self.name, sample.seq, forces, normalised)
        with self._new_frame:
            self._ring.append(frame)
            self.counters.frames += 1
            for q in self._subscribers:
                try:
                    q.put_nowait(frame)
                except queue.Full:
                    self.counters.dropped += 1
            self._new_frame.notify_all()
