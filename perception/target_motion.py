"""How far the target moved between two top views, from its seen points alone.

Between declutter actions the target should stay put; what the camera sees of it
only grows (occluders go away). So every point seen of it before should still lie
on what is seen now: the previous points (world frame, m) are aligned onto the
current ones by a translation-only point-to-point ICP (nearest neighbours, pairs
over ``TRIM_M`` left out), and the shift is the translation found; when most earlier
points have nothing of the target within ``TRIM_M`` the views cannot be aligned (NaN),
and the masks judge instead (``vacated_share``: a target carried away leaves where it
was seen). The distance left after the alignment is not used: a specular
target returns a different scatter of its surface in every capture, which reads as a
large residual without any motion (seed 4 of the benchmark read 66 mm that way).
Depth noise and the per-capture offset of the camera (a few mm) stay well under the
1 cm that counts as disturbed.
"""

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from core.errors import PerceptionError

ICP_ITERATIONS = 80  # point-to-point: a flat top slides only by its edges' pull, so it takes a few dozen
TRIM_M = 0.03  # pairs further apart than this (new occlusion, a neighbour's mixed pixels) do not pull
MAX_POINTS = 4000  # subsample for speed; the estimate does not need every pixel
MIN_POINTS = 50  # fewer seen points (a sliver beside a lid, a specular target's scattered returns) judge nothing
GONE_SHARE = 0.3  # under this share of earlier points with a current one within TRIM_M, the target left
VACATED_MAX = 0.5  # share of the target's earlier pixels left by it (not covered by anything) that says it moved
OCCLUDED_M = 0.01  # a pixel now this much nearer the camera than the target was there: something moved in front


def _subsample(points: np.ndarray, n: int) -> np.ndarray:
    if len(points) <= n:
        return points
    return points[np.linspace(0, len(points) - 1, n).astype(int)]


def unoccluded(points: np.ndarray, pixels: np.ndarray, depth_before_m: np.ndarray,
               depth_now_m: np.ndarray) -> np.ndarray:
    """The earlier target points whose pixel (same camera pose) is not now covered by something nearer
    the camera: an object pushed or dropped in front hides part of the target without moving it, and
    those points must not read as a move. Depth images in metres (0: no return)."""
    pixels = np.asarray(pixels, int)
    before = depth_before_m[pixels[:, 0], pixels[:, 1]]
    now = depth_now_m[pixels[:, 0], pixels[:, 1]]
    covered = (now > 0) & (before > 0) & (now < before - OCCLUDED_M)
    return np.asarray(points)[~covered]


def target_shift_m(previous: np.ndarray, current: np.ndarray) -> float:
    """The target's displacement (m) between two views, from its (N, 3) and (M, 3) world points; NaN when
    either view has fewer than ``MIN_POINTS`` points."""
    previous, current = np.asarray(previous, float), np.asarray(current, float)
    if len(previous) < MIN_POINTS or len(current) < MIN_POINTS:
        return float("nan")
    src = _subsample(previous, MAX_POINTS)
    tree = cKDTree(current)
    t = np.zeros(3)
    for _ in range(ICP_ITERATIONS):
        d, i = tree.query(src + t)
        near = d < TRIM_M
        if np.count_nonzero(near) < 3:
            break
        step = np.mean(current[i[near]] - (src[near] + t), axis=0)
        t += step
        if np.linalg.norm(step) < 1e-5:
            break
    d = tree.query(src + t)[0]
    if np.mean(d < TRIM_M) < GONE_SHARE:  # the two views share too little to align: judged by the masks
        return float("nan")
    return float(np.linalg.norm(t))


def vacated_share(mask_before: np.ndarray, mask_now: np.ndarray, depth_before_m: np.ndarray,
                  depth_now_m: np.ndarray) -> float:
    """Share of the target's earlier mask pixels (same camera pose) that now show neither the target nor
    something nearer the camera than it was: near 0 for a target that stayed (it only gets uncovered),
    near 1 for one carried away. Depth images in metres (0: no return)."""
    before = np.asarray(mask_before, bool)
    if not before.any():
        return float("nan")
    covered = (depth_now_m > 0) & (depth_before_m > 0) & (depth_now_m < depth_before_m - OCCLUDED_M)
    vacated = before & ~np.asarray(mask_now, bool) & ~covered
    return float(vacated.sum() / before.sum())


class TargetMoved(PerceptionError):
    """The target was seen to move during a phase that must leave it where it is (an unfelt push)."""


@dataclass(frozen=True)
class Sighting:
    """The target in one top view: its points (N, 3, world m) and their pixels (N, 2, row col), the
    view's depth image (m, 0: no return) and the target's mask. Sightings compare only from one
    camera pose (the top view's)."""

    points: np.ndarray
    pixels: np.ndarray
    depth_m: np.ndarray
    mask: np.ndarray

    @classmethod
    def of(cls, target, plane, min_height_m: float, depth_m: np.ndarray, mask: np.ndarray) -> "Sighting":
        """The target (an observation with ``points``/``pixels``) as a sighting, only its points over
        ``min_height_m`` above ``plane`` (what the segmentation counts as an object's): a target hidden
        under a lid and behind a slab showed 121 mask pixels at its foot, all table returns, which the
        alignment then pulled 26 mm onto its top once the lid was lifted (a false move; truth 0.0 mm)."""
        above = plane.height(np.asarray(target.points, float)) > min_height_m
        return cls(np.asarray(target.points)[above], np.asarray(target.pixels)[above], depth_m, mask)

    def motion_to(self, now: "Sighting") -> tuple[float, float]:
        """(shift m, vacated share) from this sighting to ``now``: ``target_shift_m`` of the earlier
        points not now hidden behind something, and ``vacated_share``; NaN where either cannot judge."""
        shift = target_shift_m(unoccluded(self.points, self.pixels, self.depth_m, now.depth_m), now.points)
        return shift, vacated_share(self.mask, now.mask, self.depth_m, now.depth_m)

    def moved(self, now: "Sighting", limit_m: float) -> str:
        """Why the target counts as moved between the two sightings ('' when it does not)."""
        shift, vacated = self.motion_to(now)
        if np.isfinite(vacated) and vacated > VACATED_MAX:
            return f"the target left {vacated:.0%} of where it was seen"
        if np.isfinite(shift) and shift > limit_m:
            return f"the target moved {shift * 1000:.0f} mm (limit {limit_m * 1000:.0f} mm)"
        return ""
