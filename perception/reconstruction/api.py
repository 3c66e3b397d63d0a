"""``reconstruct``: the call the reconstruct phase makes.

    rec = reconstruct(points_world, "mug")             # (N,3) m, world frame
    rec.points                # (2048,3) dense cloud, normalised canonical frame
    rec.T_world_canonical     # 4x4: rotation of the frame, translation = input centroid (m)
    rec.scale                 # m per normalised unit (RMS radius of the input)
    rec.points_world          # = T_world_canonical @ (scale * points), m

How the input is normalised (``canonical.py``): rotated into the canonical
orientation (``T_world_guess``'s rotation, else the world's: the object is
upright, any yaw), centred on its centroid, divided by its RMS radius, then
resampled to the network's ``input_points`` with a generator seeded by
``seed`` (so a call is deterministic). The dense output maps back with the same
transform and scale; S-TIQF then registers it onto the observed cloud.
"""

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from core.errors import PerceptionError
from perception.reconstruction import checkpoint as checkpoints
from perception.reconstruction.canonical import check_points, normalise

MIN_INPUT_POINTS = 16  # fewer than a couple of touches carries no shape

_models: dict[tuple[str, float], tuple[object, dict]] = {}


@dataclass(frozen=True, eq=False)
class Reconstruction:
    """A dense completion of one object (see the module docstring for the frames)."""

    points: np.ndarray            # (M,3) normalised canonical frame
    T_world_canonical: np.ndarray  # 4x4
    scale: float                  # m per normalised unit
    category: str
    infer_ms: float               # wall time of the network's forward pass

    @property
    def points_world(self) -> np.ndarray:
        """(M,3) the dense cloud in the world frame (m)."""
        return self.points @ (self.scale * self.T_world_canonical[:3, :3].T) + self.T_world_canonical[:3, 3]


def load_model(path=None):
    """(network, meta) for a checkpoint, loaded once per file version."""
    p = Path(path) if path is not None else checkpoints.SHIPPED
    key = (str(p.resolve()), p.stat().st_mtime if p.is_file() else -1.0)
    if key not in _models:
        _models[key] = checkpoints.load(p)
    return _models[key]


def reconstruct(points_world, category: str, T_world_guess=None, *, checkpoint=None,
                seed: int = 0) -> Reconstruction:
    """Complete a sparse (N,3) world-frame cloud (m) of a ``category`` object."""
    import torch

    net, _ = load_model(checkpoint)
    cfg = net.cfg
    if category not in cfg.categories:
        raise PerceptionError(f"category={category!r} is not in the checkpoint's categories "
                              f"{list(cfg.categories)}; pick one of them or train it with "
                              f"`cell train reconstruction --category {category}`")
    pts = check_points(points_world, "points_world")
    if len(pts) < MIN_INPUT_POINTS:
        raise PerceptionError(f"points_world has {len(pts)} points; reconstruction needs at least "
                              f"{MIN_INPUT_POINTS} (explore longer: more views or touches)")
    local, norm = normalise(pts, T_world_guess)
    rng = np.random.default_rng(seed)
    chosen = local[rng.choice(len(local), cfg.input_points, replace=len(local) < cfg.input_points)]
    x = torch.from_numpy(chosen.astype(np.float32))[None]
    c = torch.tensor([cfg.categories.index(category)])
    t0 = time.perf_counter()
    with torch.no_grad():
        _, dense = net(x, c)
    infer_ms = (time.perf_counter() - t0) * 1000.0
    return Reconstruction(dense[0].numpy().astype(np.float64), norm.T_world_canonical, norm.scale,
                          category, infer_ms)
