"""What every registration method hands back to the entry point.

It lives below both the registry (``methods``) and its members (S-TIQF and the
baselines), so the registry imports its members and the members import this,
never the registry: no import circle.
"""

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from .result import PoseCovariance


@dataclass
class MethodOutput:
    """A method's raw answer: ``T`` is ``T_scene_model``; scale per model axis.

    ``hypotheses`` are the distinct (T, scale) answers a global search found,
    best first (the first is ``T``, ``scale``); local methods leave it empty and
    the entry point uses their one answer. ``covariance`` is the filter's
    uncertainty where the method has one (S-TIQF), else None.
    """

    T: np.ndarray
    scale: np.ndarray
    iterations: int
    converged: bool
    info: dict = field(default_factory=dict)
    hypotheses: list[tuple[np.ndarray, np.ndarray]] = field(default_factory=list)
    covariance: PoseCovariance | None = None


class Method(Protocol):
    def __call__(self, model: np.ndarray, scene: np.ndarray, *, estimate_scale: bool,
                 rng: np.random.Generator, **options) -> MethodOutput: ...
