"""A probabilistic occupancy grid (log-odds voxels) in a box around the target.

World frame, metres. Cell ``(i, j, k)`` covers ``lo + voxel * [i, j, k]`` to one voxel
further. Every cell starts at the prior (p = 0.5 by default; a box around one object is
mostly free space, so the cell uses a lower prior, which also lets a virtual beam
see past a few unknown cells when gains are scored). A measurement is a bundle
of straight beams through the grid, each with a length and whether it ended on a
surface:

- a camera beam is free until its return, occupied within the depth noise of the
  return, and tells nothing about what lies behind it;
- a touch is a bundle of beams swept by the tactile pad: free along the approach,
  occupied at the contacting taxels; a touch that met nothing frees its corridor.

One integration call is one scan: a cell seen by several beams of the scan is
updated once, and a cell that is both crossed and hit in one scan counts as hit
(as in OctoMap), so the dense pixels of one image do not saturate the grid.
"""

from dataclasses import dataclass

import numpy as np

from core.errors import PerceptionError

RAY_CHUNK = 8192  # beams sampled at once: bounds the (beams x samples) arrays to tens of MB


@dataclass(frozen=True)
class LogOdds:
    """Log-odds increments of one sensor: ``free`` < 0 < ``occupied``."""

    free: float
    occupied: float


class OccupancyGrid:
    """Log-odds occupancy over the axis-aligned box ``[lo, hi]`` (world frame, m)."""

    def __init__(self, lo, hi, voxel_m: float, *, clamp: float = 4.0, prior: float = 0.5):
        lo, hi = np.asarray(lo, float), np.asarray(hi, float)
        if lo.shape != (3,) or hi.shape != (3,) or np.any(hi <= lo):
            raise PerceptionError(f"occupancy box lo={lo.tolist()} hi={hi.tolist()}: give two 3-vectors with lo < hi")
        if not voxel_m > 0:
            raise PerceptionError(f"voxel_m={voxel_m}: the voxel size must be positive (e.g. 0.005 m)")
        self.voxel = float(voxel_m)
        self.shape = tuple(int(n) for n in np.ceil((hi - lo) / self.voxel - 1e-9))
        self.lo = lo
        self.hi = lo + self.voxel * np.array(self.shape)
        if not 0.0 < prior < 1.0:
            raise PerceptionError(f"prior={prior}: the prior occupancy probability must lie in (0, 1)")
        self.clamp = float(clamp)
        self.prior_log_odds = float(np.float32(np.log(prior / (1.0 - prior))))  # as stored
        self.log_odds = np.full(self.shape, self.prior_log_odds, np.float32)

    @property
    def size(self) -> int:
        return int(np.prod(self.shape))

    def probability(self) -> np.ndarray:
        """P(occupied) per cell."""
        return 1.0 / (1.0 + np.exp(-self.log_odds))

    def entropy(self) -> np.ndarray:
        """Shannon entropy of every cell (bits): 1 for unknown, 0 for certain."""
        return binary_entropy(self.probability())

    def total_entropy(self) -> float:
        return float(self.entropy().sum())

    def centres(self) -> np.ndarray:
        """(nx, ny, nz, 3) cell centres (world frame, m)."""
        axes = [self.lo[a] + self.voxel * (np.arange(n) + 0.5) for a, n in enumerate(self.shape)]
        return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)

    def cell_index(self, points: np.ndarray) -> np.ndarray:
        """Flat cell index of each world point; -1 outside the grid."""
        ijk = np.floor((np.atleast_2d(points) - self.lo) / self.voxel).astype(np.int64)
        inside = np.all((ijk >= 0) & (ijk < self.shape), axis=1)
        flat = np.ravel_multi_index(tuple(np.clip(ijk, 0, np.array(self.shape) - 1).T), self.shape)
        return np.where(inside, flat, -1)

    # -- beams ----------------------------------------------------------------------------
    def clip_beams(self, origins: np.ndarray, dirs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Entry and exit distance (m) of each beam through the box (slab test); exit < entry: a miss."""
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = 1.0 / dirs
            t0, t1 = (self.lo - origins) * inv, (self.hi - origins) * inv
        t0 = np.where(np.isnan(t0), -np.inf, t0)
        t1 = np.where(np.isnan(t1), np.inf, t1)
        enter = np.maximum(np.minimum(t0, t1).max(axis=1), 0.0)
        leave = np.maximum(t0, t1).min(axis=1)
        return enter, leave

    def beam_cells(self, origins, dirs, t_start, t_end, step: float) -> np.ndarray:
        """(B, S) flat cell indices sampled every ``step`` m from ``t_start`` to ``t_end`` per beam.

        ``step`` should not exceed the voxel: a beam may then miss the corner of a cell,
        never a cell it crosses along its length.

        Samples past a beam's end, outside the grid, or repeating the previous
        sample's cell are -1, so each cell appears at most once per run of a beam.
        """
        span = np.maximum(t_end - t_start, 0.0)
        n = int(np.ceil(span.max() / step)) if len(span) else 0
        if n <= 0:
            return np.full((len(origins), 0), -1, np.int64)
        # Half a step in: samples on a cell boundary would skip cells along axis-aligned beams.
        t = t_start[:, None] + step * (np.arange(n)[None, :] + 0.5)
        valid = t <= t_end[:, None] + 1e-12
        pts = origins[:, None, :] + t[..., None] * dirs[:, None, :]
        ijk = np.floor((pts - self.lo) / self.voxel).astype(np.int64)
        valid &= np.all((ijk >= 0) & (ijk < self.shape), axis=2)
        flat = (ijk[..., 0] * self.shape[1] + ijk[..., 1]) * self.shape[2] + ijk[..., 2]
        flat = np.where(valid, flat, -1)
        repeat = np.zeros_like(valid)
        repeat[:, 1:] = flat[:, 1:] == flat[:, :-1]
        flat[repeat] = -1
        return flat

    def integrate(self, origins, dirs, lengths, hit, *, model: LogOdds, hit_halfwidth=0.0) -> None:
        """One scan of beams (world frame): free until ``length - halfwidth``, occupied around a hit.

        ``origins`` (B,3), ``dirs`` (B,3) unit, ``lengths`` (B,) m to the return (or the
        travel of a touch), ``hit`` (B,) bool: the beam ended on a surface. Behind a
        hit nothing is updated; a beam without a hit frees its whole length.
        """
        origins, dirs = np.atleast_2d(origins).astype(float), np.atleast_2d(dirs).astype(float)
        lengths = np.broadcast_to(np.asarray(lengths, float), len(origins))
        hit = np.broadcast_to(np.asarray(hit, bool), len(origins))
        half = np.broadcast_to(np.maximum(np.asarray(hit_halfwidth, float), 0.5 * self.voxel), len(origins))
        free_cells, hit_cells = [], []
        for s in range(0, len(origins), RAY_CHUNK):
            o, d, ln, h, w = (a[s:s + RAY_CHUNK] for a in (origins, dirs, lengths, hit, half))
            enter, leave = self.clip_beams(o, d)
            free_end = np.minimum(np.where(h, ln - w, ln), leave)
            free_cells.append(self.beam_cells(o, d, enter, free_end, 0.5 * self.voxel).ravel())
            if h.any():
                ends = o[h] + ln[h, None] * d[h]
                near = np.hstack([self.cell_index(ends - k * w[h, None] * d[h]) for k in (-1, 0, 1)])
                hit_cells.append(near)
        occupied = _unique_cells(hit_cells)
        free = np.setdiff1d(_unique_cells(free_cells), occupied, assume_unique=True)
        self.update_cells(free, model.free)
        self.update_cells(occupied, model.occupied)

    def distance_to(self, origins: np.ndarray, direction: np.ndarray, max_m: float, p_min: float,
                    p_flat: np.ndarray | None = None) -> np.ndarray:
        """Per origin (B,3, world), the distance (m) along ``direction`` to the first cell whose
        P(occupied) >= ``p_min``, sampled every half voxel up to ``max_m``; inf when none is met.
        Cells outside the grid count as clear. ``p_flat``: ``probability()`` flattened, when the
        caller asks many times of one grid state."""
        origins = np.atleast_2d(np.asarray(origins, float))
        d = np.asarray(direction, float) / np.linalg.norm(direction)
        t = 0.5 * self.voxel * np.arange(int(max_m / (0.5 * self.voxel)) + 1)
        cells = self.cell_index((origins[:, None, :] + t[None, :, None] * d).reshape(-1, 3)).reshape(len(origins), len(t))
        p_flat = self.probability().reshape(-1) if p_flat is None else p_flat
        p = np.where(cells >= 0, p_flat[np.maximum(cells, 0)], 0.0)
        blocked = p >= p_min
        return np.where(blocked.any(axis=1), t[blocked.argmax(axis=1)], np.inf)

    def mark_occupied(self, points: np.ndarray, log_odds: float) -> None:
        """Raise the cells holding ``points`` (world frame) once each, e.g. contact points."""
        self.update_cells(_unique_cells([self.cell_index(points)]), log_odds)

    def update_cells(self, flat: np.ndarray, delta: float) -> None:
        view = self.log_odds.reshape(-1)
        view[flat] = np.clip(view[flat] + delta, -self.clamp, self.clamp)

    def to_npz(self, path) -> None:
        np.savez_compressed(path, log_odds=self.log_odds, lo=self.lo, hi=self.hi, voxel_m=self.voxel,
                            entropy_bits=self.entropy().astype(np.float32))


def binary_entropy(p: np.ndarray) -> np.ndarray:
    """Entropy (bits) of Bernoulli variables with P(1) = ``p``."""
    p = np.clip(p, 1e-7, 1 - 1e-7)
    return -(p * np.log2(p) + (1 - p) * np.log2(1 - p))


def _unique_cells(chunks: list[np.ndarray]) -> np.ndarray:
    if not chunks:
        return np.zeros(0, np.int64)
    cells = np.unique(np.concatenate(chunks))
    return cells[cells >= 0]
