"""Exports of a tactile log: a coloured PLY, an NPZ of the temporal log and a PNG strip."""

from pathlib import Path

import numpy as np

from core.transforms import apply

from .log import TactileLog, single_task
from .types import TYPE_COLOURS, TYPE_NAMES

COLOUR_LUT = np.array([TYPE_COLOURS[k] for k in range(len(TYPE_NAMES))], np.uint8)


def write_ply(path: Path, points: np.ndarray, types: np.ndarray) -> Path:
    """ASCII PLY of ``points`` (N,3, m) coloured by type (green grasped, red under, blue on,
    yellow in, white none), with the type code as a vertex property ``interaction``."""
    path = Path(path)
    rgb = COLOUR_LUT[np.asarray(types, np.uint8)]
    header = ("ply\nformat ascii 1.0\ncomment tactile log: interaction 0 none 1 grasped 2 on 3 in 4 under\n"
              f"element vertex {len(points)}\nproperty float x\nproperty float y\nproperty float z\n"
              "property uchar red\nproperty uchar green\nproperty uchar blue\nproperty uchar interaction\n"
              "end_header\n")
    rows = [f"{x:.6f} {y:.6f} {z:.6f} {r} {g} {b} {t}" for (x, y, z), (r, g, b), t in zip(points, rgb, types)]
    path.write_text(header + "\n".join(rows) + ("\n" if rows else ""))
    return path


def write_npz(path: Path, log: TactileLog, poses: list | None = None) -> Path:
    """The temporal log: model points, times, per-frame labels (raw and STA), counts and first/last times."""
    sta_labels, dominant = single_task(log.labels)
    np.savez_compressed(Path(path), model=log.model, times_s=np.asarray(log.times), labels=log.labels,
                        labels_sta=sta_labels, dominant=-1 if dominant is None else dominant,
                        counts=log.counts, first_t_s=log.first_t, last_t_s=log.last_t,
                        type_names=np.array(TYPE_NAMES),
                        poses=np.asarray(poses if poses is not None else np.zeros((0, 4, 4))))
    return Path(path)


def overlay(colour: np.ndarray, model: np.ndarray, T_camera_object: np.ndarray, types: np.ndarray,
            K: np.ndarray, radius: int = 2) -> np.ndarray:
    """The colour image with the posed model points drawn in their type colours (none: grey)."""
    import cv2

    img = np.ascontiguousarray(colour.copy())
    pts = apply(T_camera_object, model)
    front = pts[:, 2] > 1e-3
    uv = np.round(pts[front, :2] / pts[front, 2:] * [K[0, 0], K[1, 1]] + [K[0, 2], K[1, 2]]).astype(int)
    order = np.argsort(types[front] > 0, kind="stable")  # touched points drawn last, on top
    for (u, v), t in zip(uv[order], types[front][order]):
        c = (150, 150, 150) if t == 0 else tuple(int(x) for x in COLOUR_LUT[t])
        cv2.circle(img, (int(u), int(v)), radius, c, -1)
    return img


def write_strip(path: Path, images: list, height: int = 180) -> Path:
    """A PNG of frames side by side, each scaled to ``height`` px."""
    import cv2

    tiles = [cv2.resize(im, (max(1, round(im.shape[1] * height / im.shape[0])), height)) for im in images]
    strip = np.hstack(tiles) if tiles else np.zeros((height, height, 3), np.uint8)
    cv2.imwrite(str(path), cv2.cvtColor(strip, cv2.COLOR_RGB2BGR))
    return Path(path)
