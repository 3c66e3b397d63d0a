"""``cell run`` on the real cell: the drivers from ``config/cell.yaml``, arms behind SafeArm.

Nothing connects until the supervisor starts the cell; a device that cannot be reached then
holds the start with its driver's message (which names the address or port and the fix).
"""

from config.schema import CellConfig
from controller.assembly import arms
from controller.assembly.cell import AssembledCell
from controller.assembly.tactile import gripper, tactile_sensors
from drivers.camera import open_camera


def real_cell(config: CellConfig) -> AssembledCell:
    homes = {"ur5": config.supervisor.ur5_home_q, "panda": config.supervisor.panda_home_q}
    return AssembledCell(ur5=arms.ur5(config), panda=arms.panda(config), gripper=gripper(config),
                         tactile=tactile_sensors(config), camera=open_camera(config.camera), homes=homes)
