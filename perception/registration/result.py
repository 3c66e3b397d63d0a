"""The result every registration method returns, and its parts."""

from dataclasses import dataclass, field

import numpy as np


@dataclass
class Hypothesis:
    """One distinct answer of the search: ``scene ~= T @ (scale * model)``.

    ``cost``: RMSE (scene units) of the scene points' nearest-model distances,
    each capped at 3 sampling floors (the search's robust yardstick).
    ``inlier_ratio``: share of scene points within 2 sampling floors of the model.
    ``rotation_from_best_deg``: angle of ``R_best^T R``. ``translation_from_best``:
    distance (scene units) between where this and the best put the model centroid.
    """

    T: np.ndarray
    scale: np.ndarray
    cost: float
    inlier_ratio: float
    rotation_from_best_deg: float = 0.0
    translation_from_best: float = 0.0


@dataclass
class PoseCovariance:
    """The quaternion filter's final uncertainty of ``T`` (S-TIQF only).

    ``quaternion``: 4x4 covariance of ``[w, x, y, z]`` (unitless, tangent to the
    unit sphere). ``rotation``: 3x3 covariance (rad^2) of a small rotation vector
    applied on the left, in the scene frame: ``R_true ~= exp([phi]x) R``.
    ``translation``: 3x3 covariance (scene units^2) of ``t``, propagated through
    ``t = mean(q) - R mean(p)`` plus the centroid's own noise. It is the filter's
    own model (each match off by about one model spacing): it sees how the points
    spread, not how they may slide along the surface, which the ambiguity test
    checks separately.
    """

    quaternion: np.ndarray
    rotation: np.ndarray
    translation: np.ndarray

    @property
    def rotation_std_deg(self) -> np.ndarray:
        """Standard deviations (deg) along the rotation covariance's principal axes."""
        return np.degrees(np.sqrt(np.clip(np.linalg.eigvalsh(self.rotation), 0.0, None)))


@dataclass
class Registration:
    """Outcome of registering a model onto a scene.

    ``T`` is ``T_scene_model`` (4x4): ``scene ~= T @ (scale * model)``, with
    ``scale`` the per-axis factors (model frame) applied before the rigid motion;
    ones when scale was not estimated. ``cost`` is the RMSE (point units) of the
    nearest-model-point distances of the scene points under the final pose, the
    same yardstick for every method, so callers can judge a fit whatever its
    ``converged`` flag says. ``iterations`` counts the method's own outer loop.
    ``hypotheses``: the distinct answers found, best (= ``T``) first.
    ``covariance``: the filter's uncertainty (None for methods without one).
    ``ambiguous``: the scene does not pin the answer down (``ambiguity_reason``
    says why); see docs/registration.md for the tests and their thresholds.
    """

    T: np.ndarray
    scale: np.ndarray = field(default_factory=lambda: np.ones(3))
    cost: float = float("nan")
    iterations: int = 0
    converged: bool = False
    runtime_s: float = 0.0
    method: str = ""
    info: dict = field(default_factory=dict)
    hypotheses: list[Hypothesis] = field(default_factory=list)
    covariance: PoseCovariance | None = None
    ambiguous: bool = False
    ambiguity_reason: str = ""
