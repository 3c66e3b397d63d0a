"""Run a camera in its own process, so that a native crash cannot take the supervisor down.

:class:`ProcessCamera` is the supervisor's side: it spawns a child (multiprocessing,
spawn context: no inherited locks or device handles), pickles an *unopened* frame
source to it and exchanges grabs and frames over one pipe (protocol and child side:
``drivers.camera.worker``). Frames arrive with their capture timestamps.

Failure handling, all on this side:
- the child dying (exit, signal, native abort) raises :class:`CameraProcessDied`;
- an error from a live source (e.g. unplugged) is raised as the child reported it,
  and the child is stopped;
- ``restart_after_timeouts`` frame timeouts in a row stop the child too (a stalled
  device usually needs reopening).
The next ``capture()`` then starts a fresh child, at most ``max_restarts`` times in
a row without a frame delivered in between; after that it raises a DeviceError
saying it gave up. Every wait has a timeout.
"""

import multiprocessing as mp
import time
from multiprocessing.connection import wait as wait_for_any
from typing import Callable

import numpy as np

from config.schema import Intrinsics
from core.errors import DeviceError, DeviceTimeout
from drivers.camera.health import CameraHealthMonitor, HealthLimits, check_frame
from drivers.camera.source import EndOfStream, FrameSource, SourceInfo
from drivers.camera.worker import camera_process_main, describe_exit, rebuild_error
from drivers.interfaces import Health, RGBDCamera, RGBDFrame

IPC_MARGIN_S = 0.5  # beyond a grab's timeout: for the child to answer and the frame to cross the pipe
CLOSE_TIMEOUT_S = 3.0  # for the child to exit after "close" before it is terminated, then killed
HUNG_GRACE_S = 0.2  # the same for a child that already stopped answering


class CameraProcessDied(DeviceError):
    """The camera process ended without being asked to (crash, abort, kill)."""


class ProcessCamera(RGBDCamera):
    """An RGBDCamera whose frame source runs in a child process.

    ``preflight`` runs here before every start and raises instead of spawning when the
    device cannot be opened safely (e.g. libk4a missing). ``last_flange_pose`` is the
    flange pose the source delivered with the last frame (replays only).
    """

    def __init__(self, source: FrameSource, *, name: str = "camera", startup_timeout_s: float = 30.0,
                 max_restarts: int = 3, restart_after_timeouts: int = 3, limits: HealthLimits | None = None,
                 preflight: Callable[[], None] | None = None):
        super().__init__(name)
        self.source, self.preflight = source, preflight
        self.startup_timeout_s, self.max_restarts = startup_timeout_s, max_restarts
        self.restart_after_timeouts = restart_after_timeouts
        self._limits = limits
        self.monitor = CameraHealthMonitor(limits)
        self.info: SourceInfo | None = None
        self.last_flange_pose: np.ndarray | None = None
        self._proc, self._conn, self._seq = None, None, 0
        self._failures_in_row, self._last_failure = 0, ""

    # --- process lifecycle -------------------------------------------------------------

    @property
    def pid(self) -> int | None:
        """The camera process's pid while one runs."""
        return self._proc.pid if self._proc is not None else None

    def _connect(self) -> None:
        self._failures_in_row, self._last_failure = 0, ""
        self._start()

    def _close(self) -> None:
        self._stop_process()

    def _start(self) -> None:
        if self.preflight is not None:
            self.preflight()
        ctx = mp.get_context("spawn")
        parent_end, child_end = ctx.Pipe(duplex=True)
        proc = ctx.Process(target=camera_process_main, args=(child_end, self.source),
                           name=f"{self.name}-process", daemon=True)
        proc.start()
        child_end.close()  # only the child holds it now: its exit shows here as end-of-file
        self._proc, self._conn = proc, parent_end
        try:
            msg = self._receive(self.startup_timeout_s)
        except DeviceTimeout:
            self._stop_process()
            raise DeviceTimeout(f"{self.name}: the camera process did not open its source within "
                                f"{self.startup_timeout_s} s; check the device, or raise camera.startup_timeout_s")
        except DeviceError:
            self._stop_process()
            raise
        if msg[0] != "ready":
            self._stop_process()
            raise rebuild_error(msg[2], f"{self.name}: {msg[3]}")
        self.info = msg[1]
        if self._limits is None:
            self.monitor.limits = HealthLimits(expected_fps=self.info.fps)

    def _stop_process(self, grace_s: float = CLOSE_TIMEOUT_S) -> None:
        """Ask the child to exit; after ``grace_s`` terminate it, then kill it."""
        proc, conn = self._proc, self._conn
        self._proc = self._conn = None
        if proc is None:
            return
        try:
            conn.send(("close",))
        except (BrokenPipeError, OSError):
            pass
        proc.join(grace_s)
        for stop in (proc.terminate, proc.kill):  # a child stuck in native code ignores "close"
            if proc.is_alive():
                stop()
                proc.join(CLOSE_TIMEOUT_S)
        conn.close()
        if not proc.is_alive():
            proc.close()

    def _fail(self, reason: str, grace_s: float = CLOSE_TIMEOUT_S) -> None:
        """Stop the child; the next capture restarts it."""
        self._last_failure = reason
        self._stop_process(grace_s)

    def _restart(self) -> None:
        if self._failures_in_row >= self.max_restarts:
            raise DeviceError(f"{self.name}: gave up after {self.max_restarts} restarts without a frame (last "
                              f"failure: {self._last_failure}); check the camera's cable, power and driver, then "
                              "reconnect it (close() and connect())")
        self._failures_in_row += 1
        self.monitor.count("restarts")
        try:
            self._start()
        except DeviceError as exc:
            self._last_failure = str(exc)
            raise

    def _receive(self, timeout_s: float):
        """The child's next message; CameraProcessDied if it ended, DeviceTimeout if silent."""
        ready = wait_for_any([self._conn, self._proc.sentinel], max(0.0, timeout_s))
        if self._conn in ready:  # read first: a child may answer and then die
            try:
                return self._conn.recv()
            except (EOFError, OSError):
                pass
        if ready:
            self._proc.join(CLOSE_TIMEOUT_S)
            how = describe_exit(self._proc.exitcode)
            self.monitor.count("process_deaths")
            self._fail(f"camera process died ({how})")
            raise CameraProcessDied(f"{self.name}: the camera process died ({how}); the supervisor is unharmed and "
                                    f"restarts it on the next capture ({self.max_restarts - self._failures_in_row} "
                                    "restarts left)")
        raise DeviceTimeout(f"{self.name}: the camera process did not answer within {timeout_s:.2f} s")

    # --- RGBDCamera ----------------------------------------------------------------------

    def intrinsics(self) -> Intrinsics:
        self.require_connected()
        if self.info is None:
            raise DeviceError(f"{self.name}: the camera process is not running; capture() restarts it")
        return self.info.intrinsics

    def capture(self, *, timeout_s: float = 1.0) -> RGBDFrame:
        self.require_connected()
        if self._proc is None:
            self._restart()
        self._seq += 1
        try:
            self._conn.send(("grab", self._seq, timeout_s))
        except (BrokenPipeError, OSError):
            pass  # the child is gone; _receive reports how
        deadline = time.monotonic() + timeout_s + IPC_MARGIN_S
        while True:
            try:
                msg = self._receive(deadline - time.monotonic())
            except DeviceTimeout as exc:
                self._timed_out(f"{exc}; it may be stuck in the camera driver")
                raise
            if msg[1] == self._seq:
                break  # anything else answers an earlier grab that timed out
        return self._reply(msg, timeout_s)

    def _reply(self, msg: tuple, timeout_s: float) -> RGBDFrame:
        kind = msg[0]
        if kind == "timeout":
            self._timed_out(msg[2])
            raise DeviceTimeout(f"{self.name}: {msg[2]}; check the camera's cable (timeout_s={timeout_s})")
        if kind == "error":
            error = rebuild_error(msg[2], f"{self.name}: {msg[3]}")
            if not isinstance(error, EndOfStream):
                self.monitor.error()
            if self.info.live:
                self._fail(msg[3])
            raise error
        _, _, t_ns, colour, depth, pose, source_fps = msg
        check_frame(self.info.intrinsics, colour, depth, f"{self.name} ({self.info.device})")
        self.monitor.frame(t_ns, depth, source_fps)
        self._failures_in_row = 0
        self.last_flange_pose = pose
        return RGBDFrame(t_ns, colour, depth, self.info.depth_scale)

    def _timed_out(self, reason: str) -> None:
        if self.monitor.timeout() >= self.restart_after_timeouts:  # a stalled child rarely answers "close"
            self._fail(f"{self.restart_after_timeouts} frame timeouts in a row ({reason})", grace_s=HUNG_GRACE_S)

    def _health(self) -> Health:
        if self._proc is not None:
            return self.monitor.health()
        left = self.max_restarts - self._failures_in_row
        plan = f"restart {self._failures_in_row + 1} of {self.max_restarts} on the next capture" if left > 0 \
            else "gave up restarting; reconnect the camera"
        return self.monitor.health(state="failed", extra=[f"camera process down ({self._last_failure}); {plan}"])
