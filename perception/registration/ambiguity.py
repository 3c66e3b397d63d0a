"""Does the scene pin the registration down? Four tests, each with its reason.

1. too few points for the degrees of freedom (6, or 9 with per-axis scale);
2. a thin strip: the scene's spread is nearly one-dimensional, so the rotation
   about the strip is barely observable;
3. a free motion: at the best pose, some motion of the model (rotation,
   translation or, with scale, stretch) barely changes any scene point's
   distance to the surface (a near-plane patch, a spherical cap): the smallest
   eigenvalue of the point-to-plane information is tiny against the largest
   (Gelfand et al. 2003, geometrically stable sampling);
4. a rival hypothesis: a distinct answer fits nearly as well as the best.
Thresholds: docs/registration.md (calibrated by ``cell bench registration --ambiguity``).
"""

from dataclasses import dataclass

import numpy as np

from core.transforms import apply, invert

from .correspondences import ModelIndex
from .result import Hypothesis

POINTS_PER_DOF = 2.0     # fewer than 2 scene points per degree of freedom: every point
                         # gives one normal constraint, and noise needs twice the minimum
STRIP_RATIO = 0.05       # second / first singular value of the centred scene below this
                         # is a strip (the failing strip: 0.008)
STABILITY_RATIO = 1e-2   # smallest / largest eigenvalue of the point-to-plane information:
                         # a motion with under 1% of the best-pinned one's information is
                         # free (full scenes: 0.008-0.25, caps on the test blob: 0.002-0.01)
RIVAL_COST_RATIO = 1.25  # a distinct hypothesis within 1.25x the best robust cost


@dataclass
class Ambiguity:
    ambiguous: bool
    reason: str          # "" when not ambiguous; else each failed test, "; " separated
    stability: float     # the eigenvalue ratio of test 3
    strip_ratio: float   # the singular-value ratio of test 2
    rival_ratio: float   # second-best / best cost (inf with one hypothesis)


def assess(model: np.ndarray, scene: np.ndarray, hypotheses: list[Hypothesis],
           estimate_scale: bool, index: ModelIndex | None = None) -> Ambiguity:
    """Run the four tests on the best of ``hypotheses`` (best first)."""
    best = hypotheses[0]
    dof = 9 if estimate_scale else 6
    reasons = []
    if len(scene) < POINTS_PER_DOF * dof:
        reasons.append(f"too few points: {len(scene)} scene points for {dof} degrees of "
                       f"freedom (need >= {POINTS_PER_DOF * dof:.0f}); add points")
    sv = np.linalg.svd(scene - scene.mean(axis=0), compute_uv=False)
    strip = float(sv[1] / sv[0])
    if strip < STRIP_RATIO:
        reasons.append(f"thin strip: spread ratio {strip:.3f} < {STRIP_RATIO} (singular "
                       f"values {np.round(sv, 3).tolist()}); add points off the strip")
    stability = surface_stability(model, scene, best, estimate_scale, index)
    if stability < STABILITY_RATIO:
        reasons.append(f"a motion is left free: stability {stability:.1e} < {STABILITY_RATIO:g} "
                       "(a flat or round patch); add points on another side")
    rival = hypotheses[1].cost / max(best.cost, 1e-300) if len(hypotheses) > 1 else np.inf
    if rival < RIVAL_COST_RATIO:
        h = hypotheses[1]
        reasons.append(f"rival hypothesis: cost ratio {rival:.2f} < {RIVAL_COST_RATIO} at "
                       f"{h.rotation_from_best_deg:.0f} deg / {h.translation_from_best:.3g} "
                       "from the best; touch where the hypotheses disagree")
    return Ambiguity(bool(reasons), "; ".join(reasons), stability, strip, float(rival))


def surface_stability(model: np.ndarray, scene: np.ndarray, best: Hypothesis,
                      estimate_scale: bool, index: ModelIndex | None = None) -> float:
    """Smallest / largest eigenvalue of the point-to-plane information at ``best``.

    Rows per scene point x (unscaled model frame) with normal n of its nearest
    model point: [((x - c) x n) / r, n] (rotation about the scene centroid c, in
    model RMS radii r, then translation), plus [n_k x_k] for scale. 1 means every
    motion changes the distances alike, 0 that one changes none.
    """
    index = index or ModelIndex.build(model)
    x = apply(invert(best.T), scene) / best.scale
    _, nearest = index.tree.query(x)
    n = index.normals[nearest]
    c = x.mean(axis=0)
    r = float(np.sqrt(((model - model.mean(axis=0)) ** 2).sum(axis=1).mean()))
    cols = [np.cross(x - c, n) / r, n]
    if estimate_scale:
        cols.append(n * (x - model.mean(axis=0)) / r)
    J = np.hstack(cols)
    eig = np.linalg.eigvalsh(J.T @ J / len(J))
    return float(max(eig[0], 0.0) / max(eig[-1], 1e-300))
