"""The cell's RGB-D recording format: a directory of PNGs, intrinsics and an index.

Layout (all JSON is UTF-8; times are ``time.monotonic_ns()`` of the recording machine,
or the simulated clock for simulated recordings)::

    DIR/intrinsics.json   width, height, fx, fy, cx, cy (px), distortion (OpenCV order),
                          depth_scale (raw units per metre), device, serial
    DIR/index.json        format, version, frame_count and one entry per frame:
                          t_ns, colour, depth (paths relative to DIR), colour_crc32,
                          depth_crc32 and T_base_flange (16 floats, row-major 4x4 pose of
                          the Panda flange in panda_base, or null when no arm was connected)
    DIR/colour/NNNNNN.png 8-bit RGB (stored as PNG colour, read back as RGB)
    DIR/depth/NNNNNN.png  16-bit single channel, raw depth (metres = raw / depth_scale)

Crash safety: frame files are written (temp name, fsync, rename) before the index
mentions them, and the index is replaced atomically every ``index_every`` frames and
on close. A crash loses at most the frames since the last index write; it never
leaves an index that names a missing or half-written file.
"""

import json
import os
import zlib
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from config.schema import Intrinsics
from core.errors import ConfigError, DeviceError
from drivers.camera.source import EndOfStream, SourceFrame, SourceInfo
from drivers.interfaces import RGBDFrame

FORMAT = "cell-rgbd-recording"
VERSION = 1
INDEX = "index.json"
INTRINSICS = "intrinsics.json"
REDO = "record it again with `cell camera record`"


class CorruptRecording(DeviceError):
    """A recording's index, intrinsics or frame files are missing, garbled or inconsistent."""


def atomic_write_json(path: Path, data, indent: int | None = None) -> None:
    """Write JSON so that a reader sees the old file or the new one, never a mix."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    _write_durable(tmp, json.dumps(data, indent=indent).encode())
    os.replace(tmp, path)
    _fsync_dir(path.parent)


def _write_durable(path: Path, payload: bytes) -> None:
    with open(path, "wb") as f:
        f.write(payload)
        f.flush()
        os.fsync(f.fileno())


def _fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _png(image: np.ndarray) -> bytes:
    ok, buf = cv2.imencode(".png", image, [cv2.IMWRITE_PNG_COMPRESSION, 1])
    if not ok:
        raise DeviceError(f"PNG encoding failed for an image of shape {image.shape} {image.dtype}")
    return buf.tobytes()


class RecordingWriter:
    """Writes a recording; use as a context manager so the index is written at the end."""

    def __init__(self, out_dir: Path, intrinsics: Intrinsics, depth_scale: float, *,
                 device: str = "", serial: str = "", index_every: int = 30):
        self.path = Path(out_dir)
        if self.path.exists() and any(self.path.iterdir()):
            raise ConfigError(f"{self.path} is not empty; record into a new or empty directory")
        (self.path / "colour").mkdir(parents=True, exist_ok=True)
        (self.path / "depth").mkdir(exist_ok=True)
        self.intrinsics, self.depth_scale, self.index_every = intrinsics, float(depth_scale), max(1, index_every)
        atomic_write_json(self.path / INTRINSICS, {**intrinsics.model_dump(), "depth_scale": self.depth_scale,
                                                   "device": device, "serial": serial}, indent=1)
        self._entries: list[dict] = []
        self.flush()

    def add(self, frame: RGBDFrame, T_base_flange: np.ndarray | None = None) -> int:
        """Write one frame (and the flange pose taken with it); returns its index."""
        h, w = frame.depth.shape
        if (w, h) != (self.intrinsics.width, self.intrinsics.height) or frame.colour.shape[:2] != (h, w):
            raise ConfigError(f"frame {w}x{h} (colour {frame.colour.shape[1]}x{frame.colour.shape[0]}) does not "
                              f"match the recording's intrinsics {self.intrinsics.width}x{self.intrinsics.height}")
        if frame.depth_scale != self.depth_scale:
            raise ConfigError(f"frame depth_scale {frame.depth_scale} differs from the recording's {self.depth_scale}")
        if self._entries and frame.t_ns <= self._entries[-1]["t_ns"]:
            raise DeviceError(f"frame t_ns={frame.t_ns} is not after the previous {self._entries[-1]['t_ns']}")
        i = len(self._entries)
        entry = {"t_ns": int(frame.t_ns)}
        for kind, image in (("colour", cv2.cvtColor(frame.colour, cv2.COLOR_RGB2BGR)),
                            ("depth", frame.depth.astype(np.uint16))):
            payload, rel = _png(image), f"{kind}/{i:06d}.png"
            tmp = self.path / kind / f".{i:06d}.png.tmp"
            _write_durable(tmp, payload)
            os.replace(tmp, self.path / rel)
            entry[kind], entry[f"{kind}_crc32"] = rel, zlib.crc32(payload)
        entry["T_base_flange"] = None if T_base_flange is None else np.asarray(T_base_flange, float).ravel().tolist()
        self._entries.append(entry)
        if len(self._entries) % self.index_every == 0:
            self.flush()
        return i

    def flush(self) -> None:
        """Replace the index with one naming every frame written so far."""
        _fsync_dir(self.path / "colour")
        _fsync_dir(self.path / "depth")
        atomic_write_json(self.path / INDEX, {"format": FORMAT, "version": VERSION,
                                              "frame_count": len(self._entries), "frames": self._entries})

    @property
    def frame_count(self) -> int:
        return len(self._entries)

    def close(self) -> None:
        self.flush()

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


@dataclass(frozen=True)
class RecordedFrame:
    """One index entry (paths relative to the recording directory)."""

    t_ns: int
    colour: str
    depth: str
    colour_crc32: int
    depth_crc32: int
    T_base_flange: np.ndarray | None


def _read_json(path: Path, what: str) -> dict:
    if not path.is_file():
        raise CorruptRecording(f"{path}: the recording has no {what}; {REDO}")
    try:
        data = json.loads(path.read_text())
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise CorruptRecording(f"{path}: the {what} is not valid JSON ({exc}); {REDO}") from exc
    if not isinstance(data, dict):
        raise CorruptRecording(f"{path}: the {what} must be a JSON object; {REDO}")
    return data


def _parse_entry(i: int, e, where: Path) -> RecordedFrame:
    try:
        pose = e["T_base_flange"]
        pose = None if pose is None else np.asarray(pose, float).reshape(4, 4)
        return RecordedFrame(int(e["t_ns"]), str(e["colour"]), str(e["depth"]), int(e["colour_crc32"]),
                             int(e["depth_crc32"]), pose)
    except (KeyError, TypeError, ValueError) as exc:
        raise CorruptRecording(f"{where}: frame entry {i} is malformed ({type(exc).__name__}: {exc}); {REDO}") from exc


@dataclass(frozen=True)
class Recording:
    """A recording opened for reading; :meth:`open` validates the index before any frame is read."""

    path: Path
    intrinsics: Intrinsics
    depth_scale: float
    device: str
    serial: str
    frames: tuple[RecordedFrame, ...]

    @classmethod
    def open(cls, path: Path) -> "Recording":
        path = Path(path)
        if not path.is_dir():
            raise ConfigError(f"recording directory {path} does not exist; check the path (camera.replay_path)")
        index = _read_json(path / INDEX, "index")
        if index.get("format") != FORMAT or index.get("version") != VERSION:
            raise CorruptRecording(f"{path / INDEX}: format {index.get('format')!r} version {index.get('version')!r}, "
                                   f"expected {FORMAT!r} version {VERSION}; {REDO} or read it with the matching version")
        raw = _read_json(path / INTRINSICS, "intrinsics file")
        try:
            depth_scale = float(raw.pop("depth_scale"))
            device, serial = str(raw.pop("device", "")), str(raw.pop("serial", ""))
            intrinsics = Intrinsics.model_validate(raw)
        except (KeyError, TypeError, ValueError) as exc:  # pydantic's ValidationError is a ValueError
            raise CorruptRecording(f"{path / INTRINSICS}: invalid intrinsics ({exc}); {REDO}") from exc
        entries = index.get("frames")
        if not isinstance(entries, list) or index.get("frame_count") != len(entries):
            raise CorruptRecording(f"{path / INDEX}: frame_count {index.get('frame_count')!r} does not match the "
                                   f"{len(entries) if isinstance(entries, list) else 'missing'} frame entries; {REDO}")
        frames = tuple(_parse_entry(i, e, path / INDEX) for i, e in enumerate(entries))
        for i, f in enumerate(frames):
            for rel in (f.colour, f.depth):
                if not (path / rel).is_file():
                    raise CorruptRecording(f"{path}: frame {i} names {rel}, which is missing; {REDO}")
            if i and f.t_ns <= frames[i - 1].t_ns:
                raise CorruptRecording(f"{path / INDEX}: frame {i} t_ns={f.t_ns} is not after frame {i - 1} "
                                       f"({frames[i - 1].t_ns}); timestamps must increase; {REDO}")
        return cls(path, intrinsics, depth_scale, device, serial, frames)

    @property
    def fps(self) -> float | None:
        """Median frame rate of the recording (Hz); None with fewer than two frames."""
        if len(self.frames) < 2:
            return None
        return 1e9 / float(np.median(np.diff([f.t_ns for f in self.frames])))

    def _image(self, i: int, kind: str) -> np.ndarray:
        entry = self.frames[i]
        rel, crc = getattr(entry, kind), getattr(entry, f"{kind}_crc32")
        payload = (self.path / rel).read_bytes()
        if zlib.crc32(payload) != crc:
            raise CorruptRecording(f"{self.path / rel}: frame {i} {kind} PNG is garbled (checksum mismatch); {REDO}")
        image = cv2.imdecode(np.frombuffer(payload, np.uint8), cv2.IMREAD_UNCHANGED)
        want = (self.intrinsics.height, self.intrinsics.width) + ((3,) if kind == "colour" else ())
        dtype = np.uint8 if kind == "colour" else np.uint16
        if image is None or image.shape != want or image.dtype != dtype:
            got = "undecodable" if image is None else f"{image.shape} {image.dtype}"
            raise CorruptRecording(f"{self.path / rel}: frame {i} {kind} is {got}, expected {want} {np.dtype(dtype)} "
                                   f"from {INTRINSICS}; {REDO}")
        return cv2.cvtColor(image, cv2.COLOR_BGR2RGB) if kind == "colour" else image

    def load(self, i: int) -> SourceFrame:
        """Frame ``i`` exactly as recorded."""
        return SourceFrame(self.frames[i].t_ns, self._image(i, "colour"), self._image(i, "depth"),
                           self.frames[i].T_base_flange)


@dataclass
class RecordingSource:
    """A FrameSource replaying a recording directory frame by frame.

    With ``loop`` the recording starts over at its end, its timestamps shifted by
    its length plus one frame period so that time keeps increasing.
    """

    path: Path
    loop: bool = False

    def open(self) -> SourceInfo:
        self._rec = Recording.open(Path(self.path))
        if not self._rec.frames:
            raise CorruptRecording(f"{self.path}: the recording holds no frames; {REDO}")
        self._next, self._lap = 0, 0
        return SourceInfo(self._rec.intrinsics, self._rec.depth_scale, f"recording {self.path}",
                          self._rec.serial, live=False, fps=self._rec.fps)

    def read(self, timeout_s: float) -> SourceFrame:
        rec = self._rec
        if self._next == len(rec.frames):
            if not self.loop:
                raise EndOfStream(f"recording {self.path} ended after {len(rec.frames)} frames; "
                                  "replay it with loop (camera.replay_loop: true) to start over")
            self._next, self._lap = 0, self._lap + 1
        frame = rec.load(self._next)
        self._next += 1
        period = int(round(1e9 / rec.fps)) if rec.fps else 1
        shift = self._lap * (rec.frames[-1].t_ns - rec.frames[0].t_ns + period)
        return SourceFrame(frame.t_ns + shift, frame.colour, frame.depth, frame.T_base_flange)

    def close(self) -> None:
        self._rec = None
