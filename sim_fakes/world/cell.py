"""The simulated cell: the world, a shared clock and every fake device, wired
together from one configuration the way the real cell is.

Device poses are chained from the arms' kinematics each time they are asked,
so moving an arm moves its gripper, fingers and camera with it.
"""

import numpy as np

from config.schema import CellConfig
from perception.tactile.contacts import finger_pose
from planning.kinematics import load_panda, load_ur5
from sim_fakes.world.arms import SimArm
from sim_fakes.world.camera import SimCamera
from sim_fakes.world.clock import SimClock
from sim_fakes.world.fingers import SimTactileSensor
from sim_fakes.world.gripper import SimGripper
from sim_fakes.world.scene import generate_scene

# Home postures: the UR5 with its tool pointing down above its base side of the
# table, the Panda in Franka's ready pose. Both keep clear of any scene.
UR5_HOME = np.array([np.pi / 2, -1.9, 1.9, -1.57, -1.5708, 0.0])
PANDA_HOME = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])


def _limits(limits) -> dict:
    """The config's joint limits for the kinematic model, so IK never picks a refused angle."""
    return {"q_min": limits.q_min, "q_max": limits.q_max, "dq_max": limits.dq_max}


class SimCell:
    """Everything the supervisor drives, simulated; ``world`` holds the ground truth."""

    def __init__(self, config: CellConfig, seed: int | None = None):
        self.config = config
        sim = config.simulation
        self.seed = sim.seed if seed is None else seed
        self.clock = SimClock()
        self.world = generate_scene(sim, config.geometry.table, self.seed)
        self.T_world_ur5_base = config.geometry.T_world_ur5_base.matrix()
        self.T_world_panda_base = config.geometry.T_world_panda_base.matrix()
        self.T_tool0_gripper = config.ur5.T_tool0_gripper.matrix()
        self.T_flange_camera = config.panda.T_flange_camera.matrix()
        self.ur5 = SimArm("ur5", load_ur5(**_limits(config.ur5.joint_limits), model=config.ur5.model), config.ur5.joint_limits, self.clock, UR5_HOME,
                          servo_dt_s=1.0 / config.ur5.rtde_frequency_hz)
        self.panda = SimArm("panda", load_panda(**_limits(config.panda.joint_limits)), config.panda.joint_limits, self.clock, PANDA_HOME)
        self.gripper = SimGripper(config.gripper, self.world, self.T_world_gripper, self.clock)
        self.tactile = [
            SimTactileSensor(s, config.gripper.finger, self.world, self._finger_pose_source(s.finger), self.clock,
                             stiffness_n_per_m=sim.taxel_stiffness_n_per_m, noise_n=sim.taxel_noise_n,
                             seed=self.seed * 101 + k)
            for k, s in enumerate(config.tactile)
        ]
        self.camera = SimCamera(config.camera, self.world, self.T_world_camera, sim.depth_noise, self.clock,
                                seed=self.seed)

    @property
    def devices(self):
        return [self.ur5, self.panda, self.gripper, *self.tactile, self.camera]

    def T_world_gripper(self) -> np.ndarray:
        return self.T_world_ur5_base @ self.ur5.tool_pose().T_base_tool @ self.T_tool0_gripper

    def T_world_finger(self, finger: str) -> np.ndarray:
        T_world_tool0 = self.T_world_ur5_base @ self.ur5.tool_pose().T_base_tool
        return finger_pose(T_world_tool0, self.T_tool0_gripper, self.config.gripper, finger, self.gripper.width_m)

    def _finger_pose_source(self, finger: str):
        return lambda: self.T_world_finger(finger)

    def T_world_camera(self) -> np.ndarray:
        return self.T_world_panda_base @ self.panda.tool_pose().T_base_tool @ self.T_flange_camera

    def __enter__(self):
        for device in self.devices:
            device.connect()
        return self

    def __exit__(self, *exc):
        for device in reversed(self.devices):
            device.close()
