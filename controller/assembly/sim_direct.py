"""``cell run --sim --stack direct``: the simulated cell's devices in this process.

The same interfaces as the real cell (arms behind SafeArm, the gripper, the taxels through
the drivers' normaliser, the RGB-D camera), without the protocol fakes and child processes
of ``SimulatedCell``: fast, for tests and benchmarks of the cycle's logic. The phases cannot
tell the two apart. Ground truth stays behind ``oracle`` (scoring and the report only).
"""

from config.schema import CellConfig
from controller.assembly.arms import sim_arms
from controller.assembly.cell import home_arms
from controller.assembly.sim_world import SimulatedWorld
from drivers.interfaces import Health


class DirectSimCell(SimulatedWorld):
    """The ``CellDevices`` of the in-process simulated cell."""

    def __init__(self, config: CellConfig, seed: int):
        super().__init__(config, seed)
        self.ur5, self.panda = sim_arms(self.sim)
        self.gripper, self.tactile, self.camera = self.sim.gripper, self.sim.tactile, self.sim.camera
        self.homes = {"ur5": config.supervisor.ur5_home_q, "panda": config.supervisor.panda_home_q}
        self._open = False

    def start(self) -> None:
        if not self._open:
            self.sim.__enter__()
            self._open = True

    def health(self) -> dict[str, Health]:
        return {d.name: d.health() for d in self.sim.devices if d.connected}

    def stop_motion(self) -> None:
        for arm in (self.ur5, self.panda):
            if arm.connected:
                arm.stop()

    def recover(self) -> None:
        pass  # the in-process devices have no link to lose

    def safe_home(self) -> None:
        home_arms((self.ur5, self.panda), self.homes)

    def close(self) -> None:
        if self._open:
            self._open = False
            self.sim.__exit__(None, None, None)
