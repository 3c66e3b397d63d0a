"""Small hand-made worlds for tests that need exact geometry."""

import numpy as np

from sim_fakes.world import SimObject, World, make_shape, table_object


def box_object(name, size, centre_xy, *, material="opaque", role="clutter", colour=(0.8, 0.2, 0.2)) -> SimObject:
    """An axis-aligned box of ``size`` (m) standing on the table at ``centre_xy``."""
    shape = make_shape("box", np.random.default_rng(0), scale_range=None,
                       size_x=size[0], size_y=size[1], size_z=size[2])
    T = np.eye(4)
    T[:2, 3] = centre_xy
    return SimObject(name, role, shape, material, np.array(colour), T)


def world_with(*objects, table=True) -> World:
    base = [table_object((1.2, 0.9), 0.04)] if table else []
    return World(base + list(objects))


def bare_cell(sim_config, objects, **simulation):
    """A SimCell whose world holds only the table and ``objects`` (the first is the target);
    ``simulation`` overrides fields of the simulation section (e.g. contact=...)."""
    from sim_fakes.world import SimCell

    config = sim_config.model_copy(deep=True)
    config.simulation = config.simulation.model_copy(update={"clutter_count": 0, "leaning_on_target": 0,
                                                             "resting_on_target": 0, **simulation})
    cell = SimCell(config, seed=1)
    objects = list(objects)
    objects[0].role = "target"
    cell.world.objects[1:] = objects
    cell.world.set_pose(objects[0].name, objects[0].T_world_object)  # drops the cached ray-casting scene
    return cell


def gripper_down_at(cell, xyz, yaw: float = 0.0) -> np.ndarray:
    """The UR5 flange pose (its base frame) that puts the true gripper frame at ``xyz`` (world, m),
    fingers pointing down; tests may use the true geometry to place things exactly."""
    c, s = np.cos(yaw), np.sin(yaw)
    R = np.array([[c, s, 0.0], [s, -c, 0.0], [0.0, 0.0, -1.0]])
    T_world_gripper = np.eye(4)
    T_world_gripper[:3, :3], T_world_gripper[:3, 3] = R, xyz
    t = cell.truth
    return np.linalg.inv(t.T_world_ur5_base) @ T_world_gripper @ np.linalg.inv(t.T_tool0_gripper)


def fingertip_z(cell) -> float:
    """Lowest point (world z, m) of the fingers at the current pose and opening."""
    g = cell.truth.gripper
    return float(min(cell.T_world_finger(f)[2, 3] - g.finger.length / 2 for f in ("left", "right")))


def plate_on_pedestal(size_xy, thickness, yaw_rad: float = 0.0):
    """A 4 x 4 x 10 cm pedestal at (0.10, -0.12) and a plate of ``size_xy`` x ``thickness`` (m) lying on it."""
    from core.transforms import make_T
    from sim_fakes.world import SimObject, make_shape

    pedestal = box_object("pedestal", (0.04, 0.04, 0.10), (0.10, -0.12))
    shape = make_shape("box", np.random.default_rng(0), scale_range=None, size_x=size_xy[0], size_y=size_xy[1],
                       size_z=thickness)
    c, s = np.cos(yaw_rad), np.sin(yaw_rad)
    R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    plate = SimObject("plate", "clutter", shape, "opaque", np.ones(3), make_T(R, [0.10, -0.12, 0.1005]),
                      relation="resting_on:pedestal")
    return pedestal, plate
