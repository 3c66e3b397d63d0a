"""The distinct answers of a search, scored on one yardstick, best first."""

import numpy as np
from scipy.spatial import cKDTree

from core.transforms import apply, invert
from perception.metrics import model_diameter

from .global_search import COST_CAP_FLOORS, sampling_floor
from .pose import pose_change
from .result import Hypothesis

DISTINCT_FRACTION = 0.05  # two answers are the same hypothesis when they move the model's
                          # points by less than 5% of its diameter (RMS): half the
                          # benchmark's success threshold (ADD < 10%), so two answers
                          # that could both count as correct are not counted twice
INLIER_FLOORS = 2.0       # a scene point within 2 sampling floors of the model is explained
                          # by it: correct clean fits sit at ~1 floor (RMS)
MAX_HYPOTHESES = 5        # more than a few alternatives tell exploration nothing new


def score(T: np.ndarray, scale: np.ndarray, scene: np.ndarray, model: np.ndarray,
          floor: float) -> tuple[float, float]:
    """(robust cost, inlier ratio) of one answer; ``floor`` of the unscaled model."""
    s_floor = floor * float(np.mean(scale))
    dist, _ = cKDTree(model * scale).query(apply(invert(T), scene))
    cost = float(np.sqrt(np.mean(np.minimum(dist, COST_CAP_FLOORS * s_floor) ** 2)))
    return cost, float(np.mean(dist <= INLIER_FLOORS * s_floor))


def displacement(a: tuple, b: tuple, model: np.ndarray) -> float:
    """RMS distance (scene units) between the model's points placed by answers a and b."""
    (Ta, sa), (Tb, sb) = a, b
    return float(np.sqrt(np.mean(np.sum((apply(Ta, model * sa) - apply(Tb, model * sb)) ** 2,
                                        axis=1))))


def distinct_hypotheses(answers: list[tuple[np.ndarray, np.ndarray]], scene: np.ndarray,
                        model: np.ndarray) -> list[Hypothesis]:
    """Score (T, scale) answers, drop near-duplicates, best (lowest cost) first.

    The first answer is the method's own and stays first whatever the scores:
    it is what ``Registration.T`` reports.
    """
    floor = sampling_floor(cKDTree(model))
    limit = DISTINCT_FRACTION * model_diameter(model)
    scored = [(T, np.asarray(s, float), *score(T, np.asarray(s, float), scene, model, floor))
              for T, s in answers]
    scored = scored[:1] + sorted(scored[1:], key=lambda r: r[2])
    kept: list[tuple] = []
    for row in scored:
        if all(displacement(row[:2], k[:2], model) >= limit for k in kept):
            kept.append(row)
        if len(kept) == MAX_HYPOTHESES:
            break
    best = kept[0]
    centroid = model.mean(axis=0)
    out = []
    for T, s, cost, inliers in kept:
        _, angle = pose_change(best[0], T)
        shift = np.linalg.norm(apply(T, (centroid * s)[None])[0]
                               - apply(best[0], (centroid * best[1])[None])[0])
        out.append(Hypothesis(T, s, cost, inliers, angle, float(shift)))
    return out
