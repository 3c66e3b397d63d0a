"""The recording format: exact round trip, crash safety, and every kind of corruption."""

import json
import zlib

import numpy as np
import pytest

from config.schema import Intrinsics
from core.errors import ConfigError, DeviceError
from drivers.camera import INDEX, CorruptRecording, EndOfStream, Recording, RecordingSource, RecordingWriter
from drivers.interfaces import RGBDFrame

INTR = Intrinsics(width=16, height=12, fx=20.0, fy=21.0, cx=8.0, cy=6.0, distortion=[0.1, -0.01, 0.0, 0.0, 0.001])


def frame(i: int) -> RGBDFrame:
    rng = np.random.default_rng(i)  # full-range values: PNG must keep every bit
    colour = rng.integers(0, 256, (12, 16, 3), dtype=np.uint8)
    depth = rng.integers(0, 65536, (12, 16), dtype=np.uint16)
    return RGBDFrame(1_000 + 33_333_333 * i, colour, depth, 1000.0)


def pose(i: int) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = [0.1 * i, -0.2, 0.5]
    return T


def record(path, n=4, index_every=30, poses=True) -> list[RGBDFrame]:
    frames = [frame(i) for i in range(n)]
    with RecordingWriter(path, INTR, 1000.0, device="test", serial="S1", index_every=index_every) as w:
        for i, f in enumerate(frames):
            w.add(f, pose(i) if poses else None)
    return frames


def test_round_trip_is_exact(tmp_path):
    frames = record(tmp_path / "rec")
    rec = Recording.open(tmp_path / "rec")
    assert rec.intrinsics == INTR and rec.depth_scale == 1000.0 and rec.serial == "S1"
    assert rec.fps == pytest.approx(30.0, rel=1e-6)
    for i, f in enumerate(frames):
        got = rec.load(i)
        assert got.t_ns == f.t_ns
        np.testing.assert_array_equal(got.colour, f.colour)
        np.testing.assert_array_equal(got.depth, f.depth)
        np.testing.assert_array_equal(got.T_base_flange, pose(i))


def test_source_replays_in_order_then_ends_or_loops_with_increasing_time(tmp_path):
    frames = record(tmp_path / "rec", n=3, poses=False)
    src = RecordingSource(tmp_path / "rec")
    info = src.open()
    assert not info.live and info.intrinsics == INTR
    assert [src.read(1.0).t_ns for _ in range(3)] == [f.t_ns for f in frames]
    with pytest.raises(EndOfStream, match="ended after 3 frames"):
        src.read(1.0)
    looped = RecordingSource(tmp_path / "rec", loop=True)
    looped.open()
    stamps = [looped.read(1.0).t_ns for _ in range(7)]
    assert np.all(np.diff(stamps) > 0)
    assert stamps[3] - stamps[2] == frames[1].t_ns - frames[0].t_ns  # one period across the seam


def test_a_crash_before_close_leaves_a_valid_index_of_the_flushed_frames(tmp_path):
    writer = RecordingWriter(tmp_path / "rec", INTR, 1000.0, index_every=2)
    for i in range(5):
        writer.add(frame(i))
    # no close(): the process "crashed"; frame 4's files exist but the index stops at 4 frames
    (tmp_path / "rec" / f".{INDEX}.tmp-999").write_text('{"frames": [trunc')  # a torn index write
    rec = Recording.open(tmp_path / "rec")
    assert len(rec.frames) == 4
    np.testing.assert_array_equal(rec.load(3).depth, frame(3).depth)


def test_empty_recording_is_valid_but_cannot_be_replayed(tmp_path):
    RecordingWriter(tmp_path / "rec", INTR, 1000.0).close()
    assert Recording.open(tmp_path / "rec").frames == ()
    with pytest.raises(CorruptRecording, match="no frames"):
        RecordingSource(tmp_path / "rec").open()


def test_writer_refuses_a_used_directory_and_frames_that_do_not_fit(tmp_path):
    record(tmp_path / "rec", n=1)
    with pytest.raises(ConfigError, match="not empty"):
        RecordingWriter(tmp_path / "rec", INTR, 1000.0)
    with RecordingWriter(tmp_path / "other", INTR, 1000.0) as w:
        small = RGBDFrame(1, np.zeros((6, 8, 3), np.uint8), np.zeros((6, 8), np.uint16), 1000.0)
        with pytest.raises(ConfigError, match="8x6"):
            w.add(small)
        w.add(frame(1))
        with pytest.raises(DeviceError, match="not after"):
            w.add(frame(0))


def _edit_index(path, change):
    index = json.loads((path / INDEX).read_text())
    change(index)
    (path / INDEX).write_text(json.dumps(index))


@pytest.mark.parametrize("corrupt, needle", [
    (lambda p: (p / "colour" / "000001.png").unlink(), "colour/000001.png, which is missing"),
    (lambda p: (p / "depth" / "000002.png").write_bytes(b"\x89PNG garbage"), "garbled"),
    (lambda p: (p / INDEX).write_text('{"format": "cell-rgbd-rec'), "not valid JSON"),
    (lambda p: (p / INDEX).unlink(), "has no index"),
    (lambda p: _edit_index(p, lambda i: i.update(frame_count=7)), "frame_count 7 does not match"),
    (lambda p: _edit_index(p, lambda i: i["frames"][2].update(t_ns=5)), "timestamps must increase"),
    (lambda p: _edit_index(p, lambda i: i["frames"][1].pop("depth")), "frame entry 1 is malformed"),
    (lambda p: _edit_index(p, lambda i: i.update(version=99)), "version 99"),
    (lambda p: (p / "intrinsics.json").write_text('{"width": 16}'), "invalid intrinsics"),
])
def test_corrupt_recordings_raise_a_clear_device_error(tmp_path, corrupt, needle):
    record(tmp_path / "rec")
    corrupt(tmp_path / "rec")
    with pytest.raises(CorruptRecording, match=needle) as err:
        rec = Recording.open(tmp_path / "rec")
        for i in range(len(rec.frames)):
            rec.load(i)
    assert isinstance(err.value, DeviceError) and "cell camera record" in str(err.value)


def test_png_that_decodes_to_the_wrong_size_is_an_index_mismatch(tmp_path):
    record(tmp_path / "rec", n=2)
    import cv2

    payload = cv2.imencode(".png", np.zeros((5, 5), np.uint16))[1].tobytes()
    (tmp_path / "rec" / "depth" / "000001.png").write_bytes(payload)
    _edit_index(tmp_path / "rec", lambda i: i["frames"][1].update(depth_crc32=zlib.crc32(payload)))
    rec = Recording.open(tmp_path / "rec")
    with pytest.raises(CorruptRecording, match=r"\(5, 5\) uint16, expected \(12, 16\)"):
        rec.load(1)


def test_missing_directory_is_a_config_error(tmp_path):
    with pytest.raises(ConfigError, match="does not exist"):
        Recording.open(tmp_path / "nowhere")
