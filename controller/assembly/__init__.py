"""The cell assembly: the one place that builds devices, arms always behind ``SafeArm``.

``build_cell(config, job, run_dir)`` gives the supervisor its ``CellDevices``: the real cell
from the config, or (``job.sim``) the simulated world behind the real client stacks.
``ur5()``, ``panda()`` and ``sim_arms()`` (``arms.py``) are the arms for everything else
(``cell`` commands, benchmarks); ``tests/controller/test_assembly.py`` fails when anything
outside this package builds an arm driver.
"""

from controller.assembly.arms import panda, sim_arms, ur5

__all__ = ["build_cell", "panda", "sim_arms", "ur5"]


def build_cell(config, job, run_dir):
    if job.sim and job.stack == "direct":
        from controller.assembly.sim_direct import DirectSimCell

        return DirectSimCell(config, job.seed)
    if job.sim:
        from controller.assembly.sim import SimulatedCell

        return SimulatedCell(config, job.seed, log_dir=run_dir / "logs")
    from controller.assembly.real import real_cell

    return real_cell(config)
