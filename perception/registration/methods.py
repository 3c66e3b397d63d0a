"""What every registration method returns to the entry point, and their registry."""

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from core.errors import PerceptionError


@dataclass
class MethodOutput:
    """A method's raw answer: ``T`` is ``T_scene_model``; scale per model axis."""

    T: np.ndarray
    scale: np.ndarray
    iterations: int
    converged: bool
    info: dict = field(default_factory=dict)


class Method(Protocol):
    def __call__(self, model: np.ndarray, scene: np.ndarray, *, estimate_scale: bool,
                 rng: np.random.Generator, **options) -> MethodOutput: ...


def _load() -> dict[str, Method]:
    """Name -> method. Imported here, on first use, so Open3D loads only if needed."""
    from .baselines import cpd, icp, open3d_global, sicp
    from .stiqf import register_stiqf

    return {
        "stiqf": register_stiqf,
        "icp": icp.register_icp,
        "sa_icp": icp.register_sa_icp,
        "sicp": sicp.register_sicp,
        "cpd": cpd.register_cpd,
        "ransac_fpfh": open3d_global.register_ransac_fpfh,
        "fgr": open3d_global.register_fgr,
    }


METHOD_NAMES = ("stiqf", "icp", "sa_icp", "sicp", "cpd", "ransac_fpfh", "fgr")


def get_method(name: str) -> Method:
    methods = _load()
    if name not in methods:
        raise PerceptionError(
            f"unknown registration method {name!r}; choose one of {sorted(methods)}")
    return methods[name]
