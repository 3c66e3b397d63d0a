"""Next-best-view candidates: camera poses on the hemisphere around the target.

Monte-Carlo samples, uniform in area on the spherical band between two
elevations, of radius ``radius_m`` (0.55 m in the seed) around the target
centroid, each looking at the centroid. A sample is kept when the Panda reaches
its flange pose (IK) without self-collision or collision with the table.
Frames: world (table), the Panda's base, its flange and the camera's optical frame
(z forward, as ``core.transforms.look_at`` builds it).
"""

from dataclasses import dataclass

import numpy as np

from core.transforms import invert, look_at
from planning.collision import table_box


@dataclass(frozen=True)
class ViewCandidate:
    """One reachable camera pose and the Panda joints (rad) that put the camera there."""

    T_world_camera: np.ndarray
    q: np.ndarray
    azimuth_rad: float
    elevation_rad: float


def hemisphere_samples(centre, radius_m: float, n: int, rng: np.random.Generator,
                       elevation_deg=(25.0, 80.0)) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``n`` eye positions (world, m), their azimuths and elevations (rad), area-uniform on the band."""
    lo, hi = np.sin(np.radians(elevation_deg[0])), np.sin(np.radians(elevation_deg[1]))
    s = rng.uniform(lo, hi, n)  # sin(elevation) uniform = uniform in area on a sphere
    azimuth = rng.uniform(-np.pi, np.pi, n)
    elevation = np.arcsin(s)
    c = np.cos(elevation)
    eyes = np.asarray(centre, float) + radius_m * np.column_stack([c * np.cos(azimuth), c * np.sin(azimuth), s])
    return eyes, azimuth, elevation


def view_candidates(centre, *, radius_m: float, n: int, rng: np.random.Generator, model, T_world_base: np.ndarray,
                    T_flange_camera: np.ndarray, q_seed: np.ndarray, elevation_deg=(25.0, 80.0),
                    ik_seeds: int = 2) -> list[ViewCandidate]:
    """Reachable, collision-free hemisphere views, ordered by azimuth then elevation (the ``uniform`` order)."""
    eyes, azimuth, elevation = hemisphere_samples(centre, radius_m, n, rng, elevation_deg)
    T_base_world = invert(T_world_base)
    table = (table_box(top_z_m=0.0).expressed_in(T_base_world),)
    to_flange = invert(T_flange_camera)
    kept = []
    for eye, az, el in zip(eyes, azimuth, elevation):
        T_world_camera = look_at(eye, centre)
        solution = model.ik(T_base_world @ T_world_camera @ to_flange, q_seed=q_seed, n_seeds=ik_seeds, rng=rng)
        if solution.success and not model.in_collision(solution.q, table):
            kept.append(ViewCandidate(T_world_camera, solution.q, float(az), float(el)))
    kept.sort(key=lambda v: (round(v.azimuth_rad, 6), v.elevation_rad))
    return kept
