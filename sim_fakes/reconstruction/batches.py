"""Batches for the reconstruction network, generated on the fly from instance pools.

``TrainingStream`` keeps ``pool_size`` instances per category (their surface
samples are the costly part: ~50 ms each), replaces ``refresh`` of them with
fresh instances at every epoch, and draws every batch's categories, instances,
poses, budgets, views, touches and noise from a generator seeded by
(seed, step): the same seed gives the same stream, step by step.
"""

import numpy as np

from perception.reconstruction.canonical import normalise
from perception.reconstruction.train import Batch
from sim_fakes.reconstruction.data import (
    TOUCH_ONLY,
    VISUO_TACTILE,
    Budget,
    Instance,
    make_instance,
    random_budget,
    resample,
    sample,
)

_BATCH_TAG, _VAL_TAG = 7919, 104729  # keep batch generators apart from instance seeds


def to_batch(samples, categories, input_points: int, rng: np.random.Generator) -> Batch:
    """Normalise world-frame samples the way inference does and stack them."""
    inputs, targets, cats, scales = [], [], [], []
    for s in samples:
        pts, norm = normalise(s.input_world)
        inputs.append(resample(pts, input_points, rng))
        targets.append(norm.from_world(s.truth_world))
        cats.append(categories.index(s.category))
        scales.append(norm.scale)
    return Batch(np.asarray(inputs, np.float32), np.asarray(targets, np.float32),
                 np.asarray(cats, np.int64), np.asarray(scales, np.float64))


class TrainingStream:
    """``stream(step) -> Batch`` over ``categories``, deterministic from ``seed``."""

    def __init__(self, categories, seed: int, *, pool_size: int = 64, refresh: int = 16,
                 batch_size: int = 16, input_points: int = 384, budget: Budget | None = None):
        self.categories = tuple(categories)
        self.seed, self.batch_size, self.input_points = int(seed), batch_size, input_points
        self.pool_size, self.refresh, self.budget = pool_size, min(refresh, pool_size), budget
        self._next_index = {c: pool_size for c in self.categories}
        self.pool: dict[str, list[Instance]] = {
            c: [make_instance(seed, "train", c, i) for i in range(pool_size)] for c in self.categories}

    def new_epoch(self, epoch: int) -> None:
        """Swap ``refresh`` instances per category for never-seen ones (none at epoch 0)."""
        if epoch == 0 or self.refresh == 0:
            return
        for c in self.categories:
            start = ((epoch - 1) * self.refresh) % self.pool_size
            for k in range(self.refresh):
                self.pool[c][(start + k) % self.pool_size] = make_instance(
                    self.seed, "train", c, self._next_index[c])
                self._next_index[c] += 1

    def __call__(self, step: int) -> Batch:
        rng = np.random.default_rng([self.seed, _BATCH_TAG, step])
        samples = []
        for _ in range(self.batch_size):
            c = self.categories[rng.integers(len(self.categories))]
            inst = self.pool[c][rng.integers(self.pool_size)]
            samples.append(sample(inst, self.budget or random_budget(rng), rng))
        return to_batch(samples, self.categories, self.input_points, rng)


def validation_batches(categories, seed: int, per_category: int = 8, input_points: int = 384,
                       budgets=(VISUO_TACTILE, TOUCH_ONLY)) -> list[Batch]:
    """Fixed held-out batches (split ``val``): one batch per category and budget."""
    out = []
    for c in categories:
        for b_idx, budget in enumerate(budgets):
            rng = np.random.default_rng([seed, _VAL_TAG, categories.index(c), b_idx])
            samples = [sample(make_instance(seed, "val", c, i), budget, rng) for i in range(per_category)]
            out.append(to_batch(samples, tuple(categories), input_points, rng))
    return out
