"""Replay recorded frames as an RGBDCamera: a recording directory, an Azure Kinect MKV
(Open3D's AzureKinectMKVReader) or a RealSense bag (Open3D's RSBagReader).

Replays serve every frame in order, as fast as they are asked for: nothing sleeps
to mimic the recorded rate, so offline perception and tests are deterministic.
Timestamps come back exactly as recorded (directory, bag) or, for MKV files whose
reader does not expose them, as ``i * 1e9 / fps`` from the first frame.
"""

import ctypes.util
import json
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from config.schema import Intrinsics
from core.errors import ConfigError, DeviceError
from drivers.camera.k4a import K4A_FIX
from drivers.camera.recording import INDEX, Recording, RecordingSource
from drivers.camera.source import EndOfStream, FrameSource, SourceCamera, SourceFrame, SourceInfo

MKV_DEPTH_SCALE = 1000.0  # Azure Kinect depth is in millimetres


def _intrinsics_from_matrix(K, width: int, height: int, where: str) -> Intrinsics:
    K = np.asarray(K, float).reshape(3, 3)
    try:
        return Intrinsics(width=int(width), height=int(height), fx=K[0, 0], fy=K[1, 1], cx=K[0, 2], cy=K[1, 2])
    except ValueError as exc:
        raise DeviceError(f"{where}: the file's intrinsics are unusable ({exc}); is it a colour+depth recording?") from exc


@dataclass
class MkvSource:
    """An Azure Kinect MKV through Open3D; needs libk4a and libk4arecord installed."""

    path: Path
    fps: float = 30.0
    find_library: Callable[[str], str | None] | None = None  # ctypes.util.find_library by default

    def open(self) -> SourceInfo:
        find = self.find_library or ctypes.util.find_library
        missing = [lib for lib in ("k4a", "k4arecord") if find(lib) is None]
        if missing:  # Open3D's MKV reader loads these at first use and may abort the process without them
            raise DeviceError(f"cannot replay {self.path}: lib{' and lib'.join(missing)} not installed; {K4A_FIX}")
        if not Path(self.path).is_file():
            raise ConfigError(f"MKV file {self.path} does not exist; check camera.replay_path")
        import open3d as o3d

        self._reader = o3d.io.AzureKinectMKVReader()
        try:
            opened = self._reader.open(str(self.path)) and self._reader.is_opened()
        except RuntimeError as exc:  # e.g. only the versioned libk4arecord.so.1.4 is installed
            raise DeviceError(f"Open3D cannot read MKV files here ({str(exc).strip()}); {K4A_FIX}") from exc
        if not opened:
            raise DeviceError(f"Open3D cannot open {self.path} as an Azure Kinect MKV; is the file complete?")
        with tempfile.TemporaryDirectory() as tmp:  # the metadata's intrinsics are only reachable as JSON
            o3d.io.write_azure_kinect_mkv_metadata(f"{tmp}/meta.json", self._reader.get_metadata())
            meta = json.loads(Path(f"{tmp}/meta.json").read_text())
        K = np.asarray(meta["intrinsic_matrix"], float).reshape(3, 3).T  # Open3D stores it column-major
        self._i = 0
        return SourceInfo(_intrinsics_from_matrix(K, meta["width"], meta["height"], str(self.path)),
                          MKV_DEPTH_SCALE, f"Azure Kinect MKV {self.path}", str(meta.get("serial_number", "")),
                          live=False, fps=self.fps)

    def read(self, timeout_s: float) -> SourceFrame:
        while not self._reader.is_eof():
            rgbd = self._reader.next_frame()
            if rgbd is None:  # captures without both images are skipped by the reader
                continue
            t_ns = int(round(self._i * 1e9 / self.fps))
            self._i += 1
            colour = np.asarray(rgbd.color)[..., :3]
            return SourceFrame(t_ns, np.ascontiguousarray(colour, np.uint8), np.asarray(rgbd.depth, np.uint16))
        raise EndOfStream(f"MKV {self.path} ended after {self._i} frames")

    def close(self) -> None:
        _close_reader(self)


@dataclass
class BagSource:
    """A RealSense bag through Open3D's RSBagReader (depth aligned to colour by the reader)."""

    path: Path

    def open(self) -> SourceInfo:
        if not Path(self.path).is_file():
            raise ConfigError(f"bag file {self.path} does not exist; check camera.replay_path")
        import open3d as o3d

        self._reader = o3d.t.io.RSBagReader()
        if not self._reader.open(str(self.path)) or not self._reader.is_opened():
            raise DeviceError(f"Open3D cannot open {self.path} as a RealSense bag (needs RGB8/BGR8 colour and Z16 "
                              "depth at one frame rate); is the file complete?")
        meta = self._reader.metadata
        self._bgr = "BGR" in str(meta.color_format).upper()
        self._n = 0
        return SourceInfo(_intrinsics_from_matrix(meta.intrinsics.intrinsic_matrix, meta.width, meta.height,
                                                  str(self.path)),
                          float(meta.depth_scale), f"RealSense bag {self.path}", str(meta.serial_number),
                          live=False, fps=float(meta.fps) or None)

    def read(self, timeout_s: float) -> SourceFrame:
        if self._reader.is_eof():
            raise EndOfStream(f"bag {self.path} ended after {self._n} frames")
        rgbd = self._reader.next_frame()
        if rgbd.is_empty():
            raise EndOfStream(f"bag {self.path} ended after {self._n} frames")
        self._n += 1
        colour = rgbd.color.as_tensor().numpy()[..., :3]
        colour = colour[..., ::-1] if self._bgr else colour
        depth = rgbd.depth.as_tensor().numpy().reshape(colour.shape[:2])
        return SourceFrame(int(self._reader.get_timestamp()) * 1000, np.ascontiguousarray(colour, np.uint8),
                           np.ascontiguousarray(depth, np.uint16))

    def close(self) -> None:
        _close_reader(self)


def _close_reader(source) -> None:
    reader, source._reader = getattr(source, "_reader", None), None
    if reader is not None and reader.is_opened():  # Open3D raises when closing a reader that never opened
        reader.close()


def replay_source(path: Path, *, loop: bool = False, fps: float = 30.0) -> FrameSource:
    """The source for a path: a directory with an index, a ``.mkv`` or a ``.bag`` file."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".mkv":
        return MkvSource(path, fps)
    if suffix == ".bag":
        return BagSource(path)
    if path.is_dir() or not path.exists():
        return RecordingSource(path, loop)
    raise ConfigError(f"cannot replay {path}: expected a recording directory, a .mkv or a .bag file")


def describe_replay(path: Path) -> str:
    """One line about what a replay path holds (validates a recording's index; DeviceError if bad)."""
    path = Path(path)
    if path.suffix.lower() in (".mkv", ".bag"):
        if not path.is_file():
            raise ConfigError(f"{path} does not exist; check camera.replay_path")
        return f"{path} ({path.stat().st_size} bytes)"
    rec = Recording.open(path)
    fps = f"{rec.fps:.1f} Hz" if rec.fps else "1 frame"
    posed = sum(f.T_base_flange is not None for f in rec.frames)
    return (f"{path / INDEX}: {len(rec.frames)} frames {rec.intrinsics.width}x{rec.intrinsics.height}, "
            f"{fps}, {posed} with flange pose")


class ReplayCamera(SourceCamera):
    """An RGBDCamera replaying ``path`` in this process.

    ``last_flange_pose`` gives the recorded flange pose of the last frame (directory
    recordings only). At the end ``capture`` raises EndOfStream (a DeviceError)
    unless ``loop`` is set.
    """

    def __init__(self, path: Path, *, loop: bool = False, fps: float = 30.0, name: str = "replay_camera"):
        super().__init__(replay_source(path, loop=loop, fps=fps), name)
        self.path = Path(path)
