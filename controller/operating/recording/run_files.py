"""What a run directory holds for a viewer, by file type and name, without knowing the phases.

    phases/<phase>/<stem>[_<step>].<ext>
        .ply          point cloud (world frame)         -> world/phases/<phase>/<stem>
        .png          colour, 16-bit depth (mm), mask   -> images/<phase>/<stem>
        .npy / .npz   (N,3) points, (4,4) pose, (N,4,4) poses, 2-D images, other arrays as tensors
        .json         the document, plus every ``T_*`` 4x4 pose inside it
A trailing ``_<digits>`` is a step number: files that differ only in it are one entity over the
``step`` timeline (the target's cloud as it grows, one camera frame per view).
"""

import json
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

_STEP = re.compile(r"^(?P<stem>.+?)_(?P<step>\d+)$")
KINDS = {".ply": "cloud", ".png": "image", ".npy": "array", ".npz": "arrays", ".json": "json"}


@dataclass(frozen=True)
class RunFile:
    path: Path
    phase: str
    stem: str  # the name without its step number
    step: int | None
    kind: str  # cloud | image | array | arrays | json


def run_files(run_dir: Path) -> list[RunFile]:
    """Every file a viewer can show, phase by phase, in step order."""
    found = []
    for path in sorted((Path(run_dir) / "phases").glob("*/*")):
        kind = KINDS.get(path.suffix.lower())
        if kind is None or not path.is_file() or path.name.startswith("."):
            continue
        match = _STEP.match(path.stem)
        stem, step = (match["stem"], int(match["step"])) if match else (path.stem, None)
        found.append(RunFile(path, path.parent.name, stem, step, kind))
    return sorted(found, key=lambda f: (f.phase, f.stem, -1 if f.step is None else f.step))


def read_cloud(path: Path) -> tuple[np.ndarray, np.ndarray | None]:
    """(N,3) points (m) and (N,3) uint8 colours or None."""
    import open3d as o3d

    cloud = o3d.io.read_point_cloud(str(path))
    points = np.asarray(cloud.points, float)
    colours = (np.asarray(cloud.colors) * 255).round().astype(np.uint8) if cloud.has_colors() else None
    return points, colours


def read_image(path: Path) -> np.ndarray:
    """As stored (16-bit stays 16-bit); colour in RGB order."""
    import cv2

    image = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if image is None:
        raise OSError(f"{path}: not a readable image")
    if image.ndim == 3 and image.shape[2] in (3, 4):
        image = cv2.cvtColor(image, cv2.COLOR_BGR2RGB if image.shape[2] == 3 else cv2.COLOR_BGRA2RGBA)
    return image


def read_arrays(f: RunFile) -> dict[str, np.ndarray]:
    """``{entity suffix: array}``: one entry for .npy, one per member for .npz."""
    if f.kind == "array":
        return {"": np.load(f.path, allow_pickle=False)}
    with np.load(f.path, allow_pickle=False) as npz:
        return {name: npz[name] for name in npz.files}


def read_json(path: Path):
    return json.loads(path.read_text(encoding="utf-8"))


def is_pose(value) -> bool:
    try:
        array = np.asarray(value, float)
    except (TypeError, ValueError):
        return False
    return array.shape == (4, 4) and np.allclose(array[3], [0, 0, 0, 1])


def poses_in(obj, prefix: str = "") -> list[tuple[str, np.ndarray]]:
    """Every ``T_*`` 4x4 pose inside a JSON document, with a path (list items by their ``name``)."""
    found = []
    if isinstance(obj, dict):
        for key, value in obj.items():
            path = f"{prefix}/{key}" if prefix else key
            if key.startswith("T_") and is_pose(value):
                found.append((path, np.asarray(value, float)))
            elif isinstance(value, (dict, list)):
                found += poses_in(value, path)
    elif isinstance(obj, list):
        for i, item in enumerate(obj):
            name = item.get("name") if isinstance(item, dict) else None
            found += poses_in(item, f"{prefix}/{name if isinstance(name, str) else i}")
    return found
