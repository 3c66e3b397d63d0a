"""Accumulation of the per-frame types on the model's points, and the single-task assumption."""

from dataclasses import dataclass, field

import numpy as np

from core.errors import PerceptionError

from .types import NONE, OBJECT_TYPES, TYPE_NAMES

N_TYPES = len(TYPE_NAMES)


def single_task(labels: np.ndarray) -> tuple[np.ndarray, int | None]:
    """Apply the single-task assumption to a (T,N) label sequence.

    A demonstration performs one task, so only one kind of object contact (on, in or
    under) is real: keep the one labelled most often over all frames and points, and
    set the others to none. Grasped and none are untouched. Returns the filtered copy
    and the dominant type (None when no object contact was labelled at all).
    """
    labels = np.asarray(labels)
    counts = {t: int(np.count_nonzero(labels == t)) for t in OBJECT_TYPES}
    if not any(counts.values()):
        return labels.copy(), None
    dominant = max(OBJECT_TYPES, key=lambda t: (counts[t], -t))  # ties: the lower code, deterministic
    out = labels.copy()
    out[np.isin(labels, [t for t in OBJECT_TYPES if t != dominant])] = NONE
    return out, dominant


@dataclass
class TactileLog:
    """The temporal log over N model points: every frame's types and their running summary.

    ``counts[p, k]`` frames in which point p had type k; ``first_t``/``last_t`` (s) the
    first and last of them (NaN when never).
    """

    model: np.ndarray  # (N,3) object frame (m)
    times: list = field(default_factory=list)
    frames: list = field(default_factory=list)

    def __post_init__(self):
        n = len(self.model)
        self.counts = np.zeros((n, N_TYPES), np.int64)
        self.first_t = np.full((n, N_TYPES), np.nan)
        self.last_t = np.full((n, N_TYPES), np.nan)

    def add(self, t_s: float, types: np.ndarray) -> None:
        types = np.asarray(types, np.uint8)
        if types.shape != (len(self.model),):
            raise PerceptionError(f"frame types have shape {types.shape}; the log has {len(self.model)} points")
        if self.times and t_s <= self.times[-1]:
            raise PerceptionError(f"frame time {t_s} s is not after the previous {self.times[-1]} s")
        rows = np.arange(len(types))
        self.counts[rows, types] += 1
        fresh = np.isnan(self.first_t[rows, types])
        self.first_t[rows[fresh], types[fresh]] = t_s
        self.last_t[rows, types] = t_s
        self.times.append(float(t_s))
        self.frames.append(types)

    @property
    def labels(self) -> np.ndarray:
        """(T,N) uint8: the type of every point in every frame."""
        return np.array(self.frames, np.uint8).reshape(len(self.frames), len(self.model))

    def summary_types(self, sta: bool = True) -> np.ndarray:
        """(N,) one type per point: its most frequent non-none type (none if never touched)."""
        labels = single_task(self.labels)[0] if sta else self.labels
        counts = np.stack([(labels == k).sum(axis=0) for k in range(N_TYPES)], axis=1)
        counts[:, NONE] = 0
        best = counts.argmax(axis=1).astype(np.uint8)
        best[counts.max(axis=1) == 0] = NONE
        return best
