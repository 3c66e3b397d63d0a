"""Replay: frames recorded from the simulated camera come back exactly, with their
timestamps and flange poses; MKV and bag replays fail cleanly where they cannot run."""

import numpy as np
import pytest

from config.schema import Intrinsics
from core.errors import ConfigError, DeviceError
from core.transforms import look_at
from drivers.camera import EndOfStream, ProcessCamera, RecordingWriter, ReplayCamera, open_camera
from sim_fakes.world import SimCamera, SimClock
from tests.sim_helpers import box_object, world_with

SMALL = Intrinsics(width=80, height=60, fx=63.0, fy=63.0, cx=40.0, cy=30.0)


def flange_pose(i: int) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = [0.3, 0.01 * i, 0.6]
    return T


@pytest.fixture(scope="module")
def sim_recording(tmp_path_factory, sim_config):
    """Four frames of the simulated camera over a box, 1/30 s apart in simulated time."""
    config = sim_config.camera.model_copy(update={"intrinsics": SMALL})
    T = look_at([0.05, 0.0, 0.7], [0.0, 0.0, 0.0], up=(0.0, 1.0, 0.0))
    clock = SimClock()
    cam = SimCamera(config, world_with(box_object("box", (0.2, 0.2, 0.1), (0.0, 0.0))), lambda: T,
                    sim_config.simulation.depth_noise, clock, seed=3)
    path = tmp_path_factory.mktemp("replay") / "rec"
    frames = []
    with cam, RecordingWriter(path, SMALL, config.depth_scale, device="simulated camera") as writer:
        for i in range(4):
            clock.advance(1 / 30)
            frames.append(cam.capture())
            writer.add(frames[-1], flange_pose(i))
    assert all(f.depth.any() for f in frames)
    return path, frames


def test_replay_gives_back_exact_frames_timestamps_and_poses(sim_recording):
    path, frames = sim_recording
    with ReplayCamera(path) as cam:
        assert cam.intrinsics() == SMALL
        for i, want in enumerate(frames):
            got = cam.capture()
            assert got.t_ns == want.t_ns and got.depth_scale == want.depth_scale
            np.testing.assert_array_equal(got.colour, want.colour)
            np.testing.assert_array_equal(got.depth, want.depth)
            np.testing.assert_array_equal(cam.last_flange_pose, flange_pose(i))
        with pytest.raises(EndOfStream, match="replay_loop"):
            cam.capture()
        health = cam.health()
        assert health.ok and health.counters["frames"] == 4 and "30.0 Hz" in health.detail


def test_looping_replay_keeps_time_increasing(sim_recording):
    path, frames = sim_recording
    with ReplayCamera(path, loop=True) as cam:
        got = [cam.capture() for _ in range(6)]
    np.testing.assert_array_equal(got[4].depth, frames[0].depth)
    assert np.all(np.diff([f.t_ns for f in got]) > 0)


def test_factory_replays_a_directory_for_any_kind_and_for_kind_replay(sim_recording, sim_config):
    path, frames = sim_recording
    real = sim_config.camera.model_copy(update={"kind": "azure_kinect"})
    with open_camera(real, replay_dir=path) as cam:  # what `cell run --camera-replay DIR` uses
        assert isinstance(cam, ReplayCamera) and cam.capture().t_ns == frames[0].t_ns
    replay = sim_config.camera.model_copy(update={"kind": "replay", "replay_path": str(path)})
    with open_camera(replay) as cam:
        np.testing.assert_array_equal(cam.capture().depth, frames[0].depth)


def test_factory_refuses_the_sim_kind(sim_config):
    with pytest.raises(ConfigError, match="--sim"):
        open_camera(sim_config.camera)


def test_mkv_replay_without_libk4a_is_a_device_error_not_an_abort(tmp_path, sim_config):
    mkv = tmp_path / "session.mkv"
    mkv.write_bytes(b"not really an mkv")
    cam = ReplayCamera(mkv, fps=30.0)
    with pytest.raises(DeviceError, match="libk4a.*libk4a1.4"):
        cam.connect()  # checked before Open3D's reader, which loads libk4a at first use
    isolated = open_camera(sim_config.camera, replay_dir=mkv)
    assert isinstance(isolated, ProcessCamera)
    with pytest.raises(DeviceError, match="libk4a"):
        isolated.connect()
    assert isolated.pid is None  # refused before any process was started


def test_garbage_bag_is_a_device_error_and_a_missing_one_a_config_error(tmp_path):
    bag = tmp_path / "session.bag"
    bag.write_bytes(b"\x00garbage" * 64)
    with pytest.raises(DeviceError, match="cannot open .* as a RealSense bag"):
        ReplayCamera(bag).connect()
    with pytest.raises(ConfigError, match="does not exist"):
        ReplayCamera(tmp_path / "missing.bag").connect()


def test_unknown_file_type_is_a_config_error(tmp_path):
    other = tmp_path / "frames.avi"
    other.write_bytes(b"x")
    with pytest.raises(ConfigError, match="expected a recording directory"):
        ReplayCamera(other)
