"""Expected information gain of virtual measurements, by casting their beams through the grid.

A candidate action (a camera view, a touch) is a bundle of beams. Along a beam,
cell ``i`` is observed when no occupied cell stopped the beam before it, so its
expected contribution is ``P(visible_i) * H_i`` with ``P(visible_i) = prod_{j<i}
(1 - p_j)`` (the occlusion-aware volumetric gain of Isler et al., ICRA 2016). A
view's beams are the camera's pixels thinned to about one per voxel footprint at
the target (each weighted by the footprints it stands for); a touch's beams are
the pad's area swept along its approach, which the pad follows until it meets
something. Gains are in bits, each cell's entropy weighted by how likely it belongs to
the target's region (``perception.target_region``) when weights are given. All
candidates are scored in one vectorised pass.
"""

from dataclasses import dataclass

import numpy as np

from core.transforms import apply, invert
from perception.occupancy import RAY_CHUNK, OccupancyGrid, binary_entropy


@dataclass(frozen=True)
class BeamBundle:
    """Beams of one virtual measurement (world frame): origins (B,3), unit dirs (B,3), lengths (B,) m."""

    origins: np.ndarray
    dirs: np.ndarray
    lengths: np.ndarray
    weights: np.ndarray  # (B,) how many voxel footprints each beam stands for

    def __len__(self) -> int:
        return len(self.origins)


def view_bundle(grid: OccupancyGrid, T_world_camera: np.ndarray, K: np.ndarray, image_size: tuple[int, int],
                max_range_m: float, n_beams: int) -> BeamBundle:
    """The beams a camera at ``T_world_camera`` (optical frame: z forward) would cast into the grid.

    Only the part of the image that sees the grid box is sampled, on a regular grid
    of about ``n_beams`` pixels, never finer than one beam per voxel at the box centre.
    """
    w, h = image_size
    corners = np.array([[x, y, z] for x in (grid.lo[0], grid.hi[0]) for y in (grid.lo[1], grid.hi[1])
                        for z in (grid.lo[2], grid.hi[2])])
    local = apply(invert(T_world_camera), corners)
    if np.any(local[:, 2] <= 1e-3):  # the box reaches behind the camera: sample the whole image
        u_lo, u_hi, v_lo, v_hi = 0.0, w - 1.0, 0.0, h - 1.0
    else:
        uv = (K[:2, :2] @ (local[:, :2] / local[:, 2:]).T).T + K[:2, 2]
        u_lo, v_lo = np.maximum(uv.min(axis=0), 0.0)
        u_hi, v_hi = np.minimum(uv.max(axis=0), [w - 1.0, h - 1.0])
    if u_hi <= u_lo or v_hi <= v_lo:
        return _empty_bundle()
    distance = float(np.linalg.norm(0.5 * (grid.lo + grid.hi) - T_world_camera[:3, 3]))
    pixel_m = distance / K[0, 0]  # footprint of one pixel at the box centre
    step_px = max(np.sqrt((u_hi - u_lo) * (v_hi - v_lo) / n_beams), grid.voxel / pixel_m)
    u, v = np.meshgrid(np.arange(u_lo, u_hi + 1e-9, step_px), np.arange(v_lo, v_hi + 1e-9, step_px))
    rays = np.column_stack([(u.ravel() - K[0, 2]) / K[0, 0], (v.ravel() - K[1, 2]) / K[1, 1], np.ones(u.size)])
    rays /= np.linalg.norm(rays, axis=1, keepdims=True)
    dirs = rays @ T_world_camera[:3, :3].T
    weight = (step_px * pixel_m / grid.voxel) ** 2
    origins = np.broadcast_to(T_world_camera[:3, 3], dirs.shape).copy()
    return BeamBundle(origins, dirs, np.full(len(dirs), max_range_m), np.full(len(dirs), weight))


def sweep_bundle(pad_points_world: np.ndarray, direction_world: np.ndarray, travel_m: float) -> BeamBundle:
    """The beams a pad sweeps: one from each pad sample point along ``direction_world`` for ``travel_m``."""
    pts = np.atleast_2d(pad_points_world).astype(float)
    d = np.asarray(direction_world, float) / np.linalg.norm(direction_world)
    return BeamBundle(pts, np.tile(d, (len(pts), 1)), np.full(len(pts), float(travel_m)), np.ones(len(pts)))


class GainScorer:
    """Scores a fixed set of bundles against a grid whose cells change between decisions.

    The beams' geometry is fixed, so the cells each beam crosses are traced once
    here; a decision only gathers the current probabilities along them.
    """

    def __init__(self, grid: OccupancyGrid, bundles: list[BeamBundle]):
        self.grid, self.n = grid, len(bundles)
        sizes = np.array([len(b) for b in bundles], int)
        self.owner = np.repeat(np.arange(self.n), sizes)
        live = [b for b in bundles if len(b)]
        origins = np.vstack([b.origins for b in live]) if live else np.zeros((0, 3))
        dirs = np.vstack([b.dirs for b in live]) if live else np.zeros((0, 3))
        lengths = np.concatenate([b.lengths for b in live]) if live else np.zeros(0)
        self.weights = np.concatenate([b.weights for b in live]) if live else np.zeros(0)
        self.chunks = []
        for s in range(0, len(origins), RAY_CHUNK):
            o, d, ln = origins[s:s + RAY_CHUNK], dirs[s:s + RAY_CHUNK], lengths[s:s + RAY_CHUNK]
            enter, leave = grid.clip_beams(o, d)
            cells = grid.beam_cells(o, d, enter, np.minimum(leave, ln), grid.voxel)
            self.chunks.append(np.where(cells < 0, grid.size, cells).astype(np.int32))  # -1 -> the sentinel

    def gains(self, weights: np.ndarray | None = None) -> np.ndarray:
        """Expected information gain (bits) of every bundle against the grid as it is now.

        ``weights`` (one per cell, in [0, 1]; e.g. ``TargetRegion.flat()``) scale each cell's
        entropy: what a cell outside the target's region would teach counts that much less.
        Occlusion is the grid's own: a weight never lets a beam see through a cell.
        """
        p_flat = self.grid.probability().reshape(-1)
        # The sentinel cell (past the end, outside, repeated): p = 0 and H = 0, it neither blocks nor counts.
        p = np.append(p_flat, 0.0).astype(np.float32)
        H_flat = binary_entropy(p_flat) if weights is None else binary_entropy(p_flat) * np.asarray(weights).reshape(-1)
        H = np.append(H_flat, 0.0).astype(np.float32)
        per_beam = []
        for cells in self.chunks:
            if cells.shape[1] == 0:
                per_beam.append(np.zeros(len(cells)))
                continue
            transmit = np.cumprod(1.0 - p[cells], axis=1)
            visible = np.hstack([np.ones((len(cells), 1), np.float32), transmit[:, :-1]])  # before the cell
            per_beam.append((visible * H[cells]).sum(axis=1))
        beams = np.concatenate(per_beam) if per_beam else np.zeros(0)
        return np.bincount(self.owner, weights=beams * self.weights, minlength=self.n)


def expected_gains(grid: OccupancyGrid, bundles: list[BeamBundle], weights: np.ndarray | None = None) -> np.ndarray:
    """Expected information gain (bits) of every bundle against the grid as it is now (one-off scoring)."""
    return GainScorer(grid, bundles).gains(weights)


def _empty_bundle() -> BeamBundle:
    z = np.zeros((0, 3))
    return BeamBundle(z, z, np.zeros(0), np.zeros(0))
