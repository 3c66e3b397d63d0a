"""Hand-built declutter scenes in a simulated cell: exact objects instead of a generated scene."""

import numpy as np

from config.loader import load_config, shipped_path
from sim_fakes.world import SimCell
from tests.sim_helpers import box_object, world_with


def sim_config(**declutter):
    config = load_config(shipped_path("sim"))
    for key, value in declutter.items():
        setattr(config.declutter, key, value)
    return config


def cell_with(config, *objects) -> SimCell:
    """A SimCell whose world holds only the table and ``objects`` (every device and both arms' contact
    models see the new world)."""
    cell = SimCell(config, 0)
    world = world_with(*objects)
    cell.world = world
    for device in (cell.camera, cell.gripper, *cell.tactile):
        device.world = world
    for arm in (cell.ur5, cell.panda):  # their contact models (issue 11) check the bodies against the world
        arm.contact.world = world
    return cell


def target_box(size=(0.06, 0.06, 0.10), xy=(0.0, 0.0), **kw):
    return box_object("target", size, xy, role="target", colour=(0.2, 0.8, 0.2), **kw)


def lid(name, size, xy, z, colour=(0.2, 0.3, 0.9)):
    """A flat box lying at height ``z`` (on whatever is below it)."""
    obj = box_object(name, size, xy, colour=colour)
    obj.T_world_object[2, 3] = z
    return obj


def separated_boxes():
    """The target and three boxes, each well apart from the others."""
    return [target_box(), box_object("b1", (0.05, 0.08, 0.06), (0.16, 0.05), colour=(0.9, 0.3, 0.2)),
            box_object("b2", (0.07, 0.05, 0.12), (-0.15, -0.08), colour=(0.9, 0.9, 0.2)),
            box_object("b3", (0.04, 0.04, 0.05), (0.02, -0.17), colour=(0.6, 0.2, 0.9))]


def rgb(*c):
    return np.array(c, float)
