"""The UR arms the cell can use: DH parameters, RTDE rate and controller version per model.

DH values are Universal Robots' published standard DH tables ("DH parameters for
calculations of kinematics and dynamics", UR support site); alpha = [pi/2, 0, 0, pi/2,
-pi/2, 0] and a1 = a4 = a5 = a6 = d2 = d3 = 0 for all four. The RTDE rate is the
controller's maximum (``frequency=-1`` in ur_rtde): 125 Hz on the CB3 series, 500 Hz
on the e-Series. The versions are what a fake controller of that series reports (a
CB3 runs PolyScope 3.x, an e-Series PolyScope 5.x); real controllers report their own.
"""

from dataclasses import dataclass

from core.errors import ConfigError


@dataclass(frozen=True)
class URModel:
    """One arm model: DH lengths (m), the series' RTDE rate (Hz) and controller version."""

    name: str  # the config's ur5.model value
    robot_model: str  # the dashboard's `get robot model` answer
    series: str  # "CB3" or "e-Series"
    d1: float
    a2: float
    a3: float
    d4: float
    d5: float
    d6: float
    max_rtde_hz: float
    controller_version: tuple[int, int, int, int]

    @property
    def dh(self) -> dict[str, float]:
        return {k: getattr(self, k) for k in ("d1", "a2", "a3", "d4", "d5", "d6")}


_CB3 = dict(series="CB3", max_rtde_hz=125.0, controller_version=(3, 15, 7, 106331))
_E = dict(series="e-Series", max_rtde_hz=500.0, controller_version=(5, 11, 1, 108318))

UR_MODELS = {
    "ur5": URModel("ur5", "UR5", d1=0.089159, a2=-0.425, a3=-0.39225, d4=0.10915, d5=0.09465, d6=0.0823, **_CB3),
    "ur5e": URModel("ur5e", "UR5", d1=0.1625, a2=-0.425, a3=-0.3922, d4=0.1333, d5=0.0997, d6=0.0996, **_E),
    "ur10": URModel("ur10", "UR10", d1=0.1273, a2=-0.612, a3=-0.5723, d4=0.163941, d5=0.1157, d6=0.0922, **_CB3),
    "ur10e": URModel("ur10e", "UR10", d1=0.1807, a2=-0.6127, a3=-0.57155, d4=0.17415, d5=0.11985, d6=0.11655,
                     **_E),
}


def ur_model(name: str) -> URModel:
    """The model named in ``ur5.model``; ConfigError naming the choices otherwise."""
    try:
        return UR_MODELS[name]
    except KeyError:
        raise ConfigError(f"ur5.model = {name!r} is not a known arm; use one of {sorted(UR_MODELS)}") from None
