"""Hand keypoints: OpenPose-style 2D keypoints per frame, lifted to 3D with depth and intrinsics.

OpenPose writes one JSON object per frame: ``{"people": [{"hand_right_keypoints_2d":
[x0, y0, c0, x1, y1, c1, ...], "hand_left_keypoints_2d": [...], ...}]}`` with pixel
coordinates (x right, y down) and a confidence c in [0, 1] (0 = not detected). A
keypoints file for the tactile log is either a JSON list of such per-frame objects,
``{"frames": [...]}``, or a directory of OpenPose's ``*_keypoints.json`` files (sorted by
name, one per frame). In the cell the hand is the robot's own fingers, known from
kinematics: their 3D points go to the log directly and skip this module.
"""

import json
from pathlib import Path

import numpy as np

from core.errors import PerceptionError

HAND_KEYS = ("hand_right_keypoints_2d", "hand_left_keypoints_2d")


def parse_openpose_frame(frame: dict, where: str = "keypoints") -> np.ndarray:
    """(K,3) rows (x px, y px, confidence) of every hand keypoint of every person in a frame."""
    if not isinstance(frame, dict) or not isinstance(frame.get("people", []), list):
        raise PerceptionError(f"{where}: expected an OpenPose frame object with a 'people' list")
    rows = []
    for person in frame.get("people", []):
        for key in HAND_KEYS:
            flat = person.get(key) or []
            if len(flat) % 3:
                raise PerceptionError(f"{where}: {key} has {len(flat)} values; OpenPose writes x, y, c triples")
            rows.append(np.asarray(flat, float).reshape(-1, 3))
    return np.vstack(rows) if rows else np.zeros((0, 3))


def load_keypoints(path: Path) -> list[np.ndarray]:
    """Per-frame (K,3) keypoint arrays from a keypoints JSON file or an OpenPose output directory."""
    path = Path(path)
    if path.is_dir():
        files = sorted(path.glob("*.json"))
        if not files:
            raise PerceptionError(f"{path}: no *.json keypoint files; give OpenPose's --write_json directory")
        return [parse_openpose_frame(_read(f), str(f)) for f in files]
    data = _read(path)
    frames = data.get("frames") if isinstance(data, dict) else data
    if not isinstance(frames, list):
        raise PerceptionError(f"{path}: expected a list of OpenPose frames or {{'frames': [...]}}")
    return [parse_openpose_frame(f, f"{path} frame {i}") for i, f in enumerate(frames)]


def _read(path: Path):
    if not path.is_file():
        raise PerceptionError(f"keypoints file {path} does not exist; check --keypoints")
    try:
        return json.loads(path.read_text())
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise PerceptionError(f"{path}: not valid JSON ({exc})") from exc


def lift_keypoints(keypoints: np.ndarray, depth_m: np.ndarray, K: np.ndarray, *, min_confidence: float = 0.1,
                   window: int = 2) -> np.ndarray:
    """(M,3) camera-frame points (m) of the confident keypoints that have depth.

    Each keypoint takes the median of the valid depths in a (2*window+1)^2 pixel window
    around it (keypoints sit on edges, where a single pixel may miss the hand) and is
    back-projected through the pinhole ``K``. Keypoints without depth are dropped.
    """
    kp = np.asarray(keypoints, float).reshape(-1, 3)
    h, w = depth_m.shape
    kp = kp[(kp[:, 2] >= min_confidence) & (kp[:, 0] >= 0) & (kp[:, 0] < w) & (kp[:, 1] >= 0) & (kp[:, 1] < h)]
    out = []
    for x, y, _ in kp:
        c, r = int(round(x)), int(round(y))
        patch = depth_m[max(0, r - window):r + window + 1, max(0, c - window):c + window + 1]
        valid = patch[patch > 0]
        if valid.size:
            z = float(np.median(valid))
            out.append([(x - K[0, 2]) / K[0, 0] * z, (y - K[1, 2]) / K[1, 1] * z, z])
    return np.array(out, float).reshape(-1, 3)


def project_points(points: np.ndarray, K: np.ndarray) -> np.ndarray:
    """(N,2) pixel coordinates (x, y) of camera-frame points through the pinhole ``K``."""
    p = np.asarray(points, float).reshape(-1, 3)
    return np.column_stack([K[0, 0] * p[:, 0] / p[:, 2] + K[0, 2], K[1, 1] * p[:, 1] / p[:, 2] + K[1, 2]])


def openpose_frame(pixels: np.ndarray, confidence: float = 1.0, key: str = "hand_right_keypoints_2d") -> dict:
    """An OpenPose frame object holding one person's hand keypoints at ``pixels`` (N,2)."""
    flat = np.column_stack([pixels, np.full(len(pixels), confidence)]).ravel().tolist() if len(pixels) else []
    return {"version": 1.3, "people": [{key: flat}] if flat else []}
