"""What each phase's job function takes, from the assembled cell the supervisor holds.

The cell (``controller.assembly``: the simulated one in process or behind the real client
stacks, or the real one) gives its arms behind SafeArm, gripper, taxels and camera; the
mounts come from the configuration (nominal, what calibration corrects), never from the
simulated world's truth. ``target_mask_source`` is the target selector's input in sim (the
camera's semantic mask, issue 14's configured selector for the simulated cell).
"""

from config.nominal import NominalGeometry
from controller.phases.declutter.devices import DeclutterDevices
from controller.phases.explore_actions import ExplorationDevices


def declutter_devices(cell) -> DeclutterDevices:
    geo = NominalGeometry.of(cell.config)
    return DeclutterDevices(cell.ur5, cell.panda, cell.gripper, cell.camera, geo.T_world_ur5_base,
                            geo.T_world_panda_base, geo.T_tool0_gripper, geo.T_flange_camera,
                            getattr(cell, "target_mask_source", None))


def exploration_devices(cell) -> ExplorationDevices:
    geo = NominalGeometry.of(cell.config)
    return ExplorationDevices(cell.config, cell.ur5, cell.panda, cell.camera, cell.tactile, cell.gripper,
                              geo.T_world_ur5_base, geo.T_tool0_gripper, geo.T_world_panda_base, geo.T_flange_camera)
