"""The result every registration method returns."""

from dataclasses import dataclass, field

import numpy as np


@dataclass
class Registration:
    """Outcome of registering a model onto a scene.

    ``T`` is ``T_scene_model`` (4x4): ``scene ~= T @ (scale * model)``, with
    ``scale`` the per-axis factors (model frame) applied before the rigid motion;
    ones when scale was not estimated. ``cost`` is the RMSE (point units) of the
    nearest-model-point distances of the scene points under the final pose, the
    same yardstick for every method, so callers can judge a fit whatever its
    ``converged`` flag says. ``iterations`` counts the method's own outer loop.
    """

    T: np.ndarray
    scale: np.ndarray = field(default_factory=lambda: np.ones(3))
    cost: float = float("nan")
    iterations: int = 0
    converged: bool = False
    runtime_s: float = 0.0
    method: str = ""
    info: dict = field(default_factory=dict)
