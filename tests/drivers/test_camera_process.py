"""The camera process: frames and timestamps cross intact, and a dying, hanging or
failing camera is reported and restarted without harming this (the test) process.

The fake sources below are pickled to the spawned child, which imports this module
by name; keep its imports light (no open3d) so that every spawn stays fast.
"""

import ctypes
import multiprocessing as mp
import os
import threading
import time
from dataclasses import dataclass

import numpy as np
import pytest

from config.schema import Intrinsics
from core.errors import ConfigError, DeviceError, DeviceTimeout
from drivers.camera import (
    CameraProcessDied,
    EndOfStream,
    ProcessCamera,
    RecordingSource,
    RecordingWriter,
    SourceFrame,
    SourceInfo,
    camera_process_main,
    describe_exit,
)
from drivers.interfaces import RGBDFrame

INTR = Intrinsics(width=32, height=24, fx=30.0, fy=30.0, cx=16.0, cy=12.0)


def synthetic_images(i: int, width: int = 32) -> tuple[np.ndarray, np.ndarray]:
    colour = np.zeros((24, width, 3), np.uint8)
    colour[..., 0], colour[..., 1] = i % 256, np.arange(width, dtype=np.uint8)
    depth = (500 + i + np.arange(24 * width).reshape(24, width)).astype(np.uint16)
    return colour, depth


def die(how: str) -> None:
    if how == "exit":
        os._exit(7)
    if how == "abort":  # what a C++ terminate() does, e.g. Open3D without libk4a
        os.abort()
    ctypes.string_at(0)  # a real segmentation fault in native code


@dataclass
class FakeSource:
    """A deterministic camera with fault injection; ``live`` ones produce frames every ``period_s``."""

    live: bool = False
    period_s: float = 0.005
    crash_at: int | None = None
    crash_how: str = "exit"
    fail_at: int | None = None
    hang_at: int | None = None
    width: int = 32
    open_error: str | None = None

    def open(self) -> SourceInfo:
        if self.open_error == "config":
            raise ConfigError("camera.intrinsics.fx=-1 is not positive (test)")
        if self.open_error == "native":
            raise RuntimeError("native open failed (test)")
        self._i, self._tick = 0, threading.Event()  # never set: its wait is the fake device's frame clock
        return SourceInfo(INTR, 1000.0, "fake", "F1", live=self.live, fps=1.0 / self.period_s)

    def read(self, timeout_s: float) -> SourceFrame:
        i, self._i = self._i, self._i + 1
        if i == self.crash_at:
            die(self.crash_how)
        if i == self.fail_at:
            raise DeviceError("fake camera unplugged (test)")
        if i == self.hang_at:
            self._tick.wait(60)  # stuck in the "driver"; the parent kills the process long before
        if self.live:
            self._tick.wait(self.period_s)
        colour, depth = synthetic_images(i, self.width)
        return SourceFrame(time.monotonic_ns() if self.live else (i + 1) * 1_000_000, colour, depth)

    def close(self) -> None:
        pass


@pytest.fixture(autouse=True)
def no_child_left_behind():
    yield
    children = mp.active_children()  # also reaps finished ones
    assert not children, f"camera processes still running: {children}"


def test_live_frames_cross_with_capture_timestamps_taken_after_the_request():
    with ProcessCamera(FakeSource(live=True), name="fake") as cam:
        assert cam.intrinsics() == INTR and cam.pid != os.getpid()
        for _ in range(3):
            before = time.monotonic_ns()
            frame = cam.capture(timeout_s=2.0)
            assert before < frame.t_ns <= time.monotonic_ns()  # CLOCK_MONOTONIC is shared by both processes
            assert frame.colour.shape == (24, 32, 3) and frame.depth.dtype == np.uint16
        health = cam.health()
        assert health.ok and health.counters["frames"] == 3 and "Hz" in health.detail
    assert cam.pid is None


def test_replay_through_the_process_gives_exact_frames_timestamps_and_poses(tmp_path):
    written = []
    with RecordingWriter(tmp_path / "rec", INTR, 1000.0) as writer:
        for i in range(3):
            colour, depth = synthetic_images(i)
            written.append(RGBDFrame(10_000 + i * 33_000_000, colour, depth, 1000.0))
            writer.add(written[-1], np.diag([1.0, 1.0, 1.0, 1.0]) * (i + 1))
    with ProcessCamera(RecordingSource(tmp_path / "rec"), name="replay") as cam:
        for i, want in enumerate(written):
            got = cam.capture()
            assert got.t_ns == want.t_ns
            np.testing.assert_array_equal(got.colour, want.colour)
            np.testing.assert_array_equal(got.depth, want.depth)
            np.testing.assert_array_equal(cam.last_flange_pose, np.diag([1.0] * 4) * (i + 1))
        with pytest.raises(EndOfStream):
            cam.capture()
        health = cam.health()  # an ended replay is neither a dead process nor an error
        assert cam.pid is not None and health.ok and health.counters["errors"] == 0


def test_a_segfaulting_camera_is_reported_and_restarted():
    with ProcessCamera(FakeSource(crash_at=2, crash_how="segv"), name="fake", max_restarts=2) as cam:
        first_pid = cam.pid
        assert [cam.capture().t_ns for _ in range(2)] == [1_000_000, 2_000_000]
        with pytest.raises(CameraProcessDied, match="SIGSEGV"):
            cam.capture()
        assert not cam.health().ok and "restart 1 of 2" in cam.health().detail
        assert cam.capture().t_ns == 1_000_000  # a fresh process, a fresh device
        assert cam.pid != first_pid
        assert cam.health().counters["process_deaths"] == 1 and cam.health().counters["restarts"] == 1


def test_restarts_are_bounded_and_then_it_gives_up():
    with ProcessCamera(FakeSource(crash_at=0, crash_how="abort"), name="fake", max_restarts=1) as cam:
        for _ in range(2):  # the first process and its one restart both abort at the first frame
            with pytest.raises(CameraProcessDied, match="SIGABRT"):
                cam.capture()
        with pytest.raises(DeviceError, match="gave up after 1 restarts") as err:
            cam.capture()
        assert not isinstance(err.value, CameraProcessDied) and cam.pid is None
        assert cam.health().state == "failed" and "gave up" in cam.health().detail


def test_exit_descriptions():
    assert describe_exit(7) == "exit code 7" and describe_exit(-9) == "killed by signal SIGKILL"
    assert describe_exit(None) == "still running"


def test_a_hung_camera_times_out_and_is_killed_then_restarted():
    with ProcessCamera(FakeSource(hang_at=1), name="fake", restart_after_timeouts=1) as cam:
        cam.capture(timeout_s=0.2)
        t0 = time.monotonic()
        with pytest.raises(DeviceTimeout, match="did not answer"):
            cam.capture(timeout_s=0.2)
        assert time.monotonic() - t0 < 5.0 and cam.pid is None  # killed, not waited on for 60 s
        assert cam.capture(timeout_s=2.0).t_ns == 1_000_000


def test_unplugged_mid_stream_raises_the_drivers_error_and_replugging_recovers():
    plugged = [True]

    def preflight():
        if not plugged[0]:
            raise DeviceError("no fake camera on USB; replug it (test)")

    with ProcessCamera(FakeSource(live=True, fail_at=50), name="fake", preflight=preflight) as cam:
        with pytest.raises(DeviceError, match="unplugged") as err:
            for _ in range(60):
                cam.capture(timeout_s=2.0)
        assert not isinstance(err.value, CameraProcessDied)
        plugged[0] = False
        with pytest.raises(DeviceError, match="replug it"):
            cam.capture()  # the restart's preflight refuses: no process is spawned
        assert cam.pid is None
        plugged[0] = True
        assert cam.capture(timeout_s=2.0).depth.shape == (24, 32)


def test_frames_that_do_not_match_the_intrinsics_are_a_config_error():
    with ProcessCamera(FakeSource(width=40), name="fake") as cam:
        with pytest.raises(ConfigError, match="frames are 40x24 but camera.intrinsics says 32x24"):
            cam.capture()


@pytest.mark.parametrize("kind, error, needle", [
    ("config", ConfigError, "fx=-1"),
    ("native", DeviceError, "RuntimeError: native open failed"),
])
def test_open_errors_in_the_child_come_back_as_cell_errors(kind, error, needle):
    cam = ProcessCamera(FakeSource(open_error=kind), name="fake")
    with pytest.raises(error, match=needle):
        cam.connect()
    assert not cam.connected and cam.pid is None


def test_the_child_ends_by_itself_when_its_parent_end_closes():
    ctx = mp.get_context("spawn")
    parent_end, child_end = ctx.Pipe(duplex=True)
    proc = ctx.Process(target=camera_process_main, args=(child_end, FakeSource()), daemon=True)
    proc.start()
    child_end.close()
    assert parent_end.poll(30) and parent_end.recv()[0] == "ready"
    parent_end.close()  # as if the supervisor had died: no "close" message
    proc.join(10)
    assert proc.exitcode == 0
