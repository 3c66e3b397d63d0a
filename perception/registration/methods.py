"""The registry of registration methods: name -> function (see ``method_output``)."""

from core.errors import PerceptionError

from .method_output import Method


def _load() -> dict[str, Method]:
    """Name -> method. Imported here, on first use, so Open3D loads only if needed."""
    from .baselines import cpd, icp, open3d_global, sicp
    from .stiqf import register_stiqf

    return {
        "stiqf": register_stiqf,
        "icp": icp.register_icp,
        "sa_icp": icp.register_sa_icp,
        "sicp": sicp.register_sicp,
        "sa_sicp": sicp.register_sa_sicp,
        "cpd": cpd.register_cpd,
        "ransac_fpfh": open3d_global.register_ransac_fpfh,
        "fgr": open3d_global.register_fgr,
    }


METHOD_NAMES = ("stiqf", "icp", "sa_icp", "sicp", "sa_sicp", "cpd", "ransac_fpfh", "fgr")


def get_method(name: str) -> Method:
    methods = _load()
    if name not in methods:
        raise PerceptionError(
            f"unknown registration method {name!r}; choose one of {sorted(methods)}")
    return methods[name]
