"""The cell assembly: the one place that builds arms for the rest of the code.

Every arm it hands out is the driver wrapped in ``SafeArm`` with the configuration's
limits (``config/safety_limits.py``), so phases, jobs, ``cell`` commands and benchmarks
never hold a raw driver: ``tests/controller/test_assembly.py`` walks the code and fails
when anything else constructs an arm driver. The raw driver stays reachable as
``safe.arm`` for what only it offers (the UR5's ``io_thread_ids``, the Panda's camera),
never for commands.
"""

from config.safety_limits import panda_safety_limits, ur5_safety_limits
from config.schema import CellConfig
from controller.safety import SafeArm


def ur5(config: CellConfig, **overrides) -> SafeArm:
    """The UR5 over RTDE; ``overrides`` replace ``ur5`` config fields (``host``, ``rtde_frequency_hz``...),
    and the limits follow them (the servo period is the RTDE rate's)."""
    from drivers.ur5 import UR5RTDEArm

    if overrides:
        config = config.model_copy(update={"ur5": config.ur5.model_copy(update=overrides)})
    return SafeArm(UR5RTDEArm(config.ur5), ur5_safety_limits(config))


def panda(config: CellConfig, *, endpoint: str | None = None, key_prefix: str | None = None,
          **overrides) -> SafeArm:
    """The Panda through its Zenoh bridge; ``overrides`` replace ``panda`` config fields."""
    from drivers.panda import PandaZenoh

    if overrides:
        config = config.model_copy(update={"panda": config.panda.model_copy(update=overrides)})
    return SafeArm(PandaZenoh(config.panda, endpoint=endpoint, key_prefix=key_prefix), panda_safety_limits(config))


def sim_arms(cell) -> tuple[SafeArm, SafeArm]:
    """The simulated cell's UR5 and Panda (``sim_fakes.world.SimCell``), behind the same envelope."""
    return SafeArm(cell.ur5, ur5_safety_limits(cell.config)), SafeArm(cell.panda, panda_safety_limits(cell.config))
