"""The simulated cell: the world, a shared clock and every fake device, wired
together from one configuration the way the real cell is.

Device poses are chained from the arms' kinematics each time they are asked,
so moving an arm moves its gripper, fingers and camera with it. The chain uses the
cell's true geometry (``truth.py``: the nominal config plus seeded perturbations),
which only the simulation knows, and the arms' true flange poses (what they report carries
``simulation.kinematic_noise``); the arms check their bodies against the world on
every step (``contact.py``), and a held object follows the gripper.
"""

import numpy as np

from config.hand_geometry import T_gripper_finger, finger_box
from config.schema import CellConfig
from planning.kinematics import load_panda, load_ur5
from sim_fakes.world.arms import SimArm
from sim_fakes.world.bodies import Body, box_surface, camera_body, gripper_housing, link_bodies
from sim_fakes.world.camera import SimCamera
from sim_fakes.world.clock import SimClock
from sim_fakes.world.contact import ArmContact
from sim_fakes.world.fingers import SimTactileSensor
from sim_fakes.world.force_reading import TCPForceError
from sim_fakes.world.gripper import SimGripper
from sim_fakes.world.scene import generate_scene
from sim_fakes.world.truth import true_geometry

# Home postures: the UR5 with its tool pointing down above its base side of the
# table, the Panda in Franka's ready pose. Both keep clear of any scene.
UR5_HOME = np.array([np.pi / 2, -1.9, 1.9, -1.57, -1.5708, 0.0])
PANDA_HOME = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
FINGER_SPACING_M = 0.004  # finger body samples for the arm's contact check


def _limits(limits) -> dict:
    """The config's joint limits for the kinematic model, so IK never picks a refused angle."""
    return {"q_min": limits.q_min, "q_max": limits.q_max, "dq_max": limits.dq_max}


class SimCell:
    """Everything the supervisor drives, simulated; ``world`` and ``truth`` hold the ground truth."""

    def __init__(self, config: CellConfig, seed: int | None = None):
        self.config = config
        sim = config.simulation
        self.seed = sim.seed if seed is None else seed
        self.clock = SimClock()
        self.world = generate_scene(sim, config.geometry.table, self.seed)
        self.truth = true_geometry(config, self.seed)
        self.ur5 = SimArm("ur5", load_ur5(**_limits(config.ur5.joint_limits), model=config.ur5.model), config.ur5.joint_limits, self.clock, UR5_HOME,
                          servo_dt_s=1.0 / config.ur5.rtde_frequency_hz)
        self.panda = SimArm("panda", load_panda(**_limits(config.panda.joint_limits)), config.panda.joint_limits, self.clock, PANDA_HOME)
        noise = sim.kinematic_noise
        for k, arm in enumerate((self.ur5, self.panda)):
            arm.report_noise(noise.position_m, noise.rotation_rad, seed=self.seed * 7 + k)
        c = sim.contact
        self.gripper = SimGripper(self.truth.gripper, self.world, self.T_world_gripper, self.clock,
                                  pad_stiffness_n_per_m=sim.taxel_stiffness_n_per_m, friction=c.pad_friction,
                                  density_kg_m3=c.object_density_kg_m3)
        self.tactile = [
            SimTactileSensor(s, config.gripper.finger, self.world, self._finger_pose_source(s.finger), self.clock,
                             stiffness_n_per_m=sim.taxel_stiffness_n_per_m, noise_n=sim.taxel_noise_n,
                             seed=self.seed * 101 + k, model=sim.taxels, friction=c.pad_friction)
            for k, s in enumerate(config.tactile)
        ]
        self.camera = SimCamera(config.camera, self.world, self.T_world_camera, sim.depth_noise, self.clock,
                                seed=self.seed, effects=sim.camera_effects)
        self._attach_contact()

    def _attach_contact(self) -> None:
        c, t = self.config.simulation.contact, self.truth
        ur5 = ArmContact(self.world, self.ur5.model, t.T_world_ur5_base, link_bodies("ur5.urdf", "base"),
                         self._ur5_tool_bodies, c, ignore=self.gripper.ignored_objects)
        self.ur5.attach_contact(ur5, c.ur5_protective_stop_force_n, "protective stop", c.check_step_rad)
        self.ur5.report_force(TCPForceError.from_config(c, seed=self.seed * 13 + 1))
        self.ur5.after_step.append(self.gripper.follow)
        panda_tool = [camera_body(t.T_flange_camera)]
        panda = ArmContact(self.world, self.panda.model, t.T_world_panda_base, link_bodies("panda.urdf", "panda_link0"),
                           lambda: panda_tool, c)
        self.panda.attach_contact(panda, c.panda_collision_force_n, "collision reflex", c.check_step_rad)
        half, centre = finger_box(t.gripper)
        self._finger_points = box_surface(half, FINGER_SPACING_M) + centre
        pitch = np.mean([p.pitch_m for s in self.config.tactile for p in s.pads])
        k_point = self.config.simulation.taxel_stiffness_n_per_m * FINGER_SPACING_M ** 2 / pitch ** 2
        ur5.pad_stiffness = {"left_finger": k_point, "right_finger": k_point}
        self._housing = gripper_housing(t.T_tool0_gripper)

    def _ur5_tool_bodies(self) -> list[Body]:
        """The gripper housing and both fingers at the current jaw opening, in the tool0 frame."""
        out = [self._housing]
        for finger in ("left", "right"):
            T = self.truth.T_tool0_gripper @ T_gripper_finger(self.truth.gripper, finger, self.gripper.width_m)
            out.append(Body(f"{finger}_finger", "tool", self._finger_points @ T[:3, :3].T + T[:3, 3]))
        return out

    @property
    def devices(self):
        return [self.ur5, self.panda, self.gripper, *self.tactile, self.camera]

    def T_world_gripper(self) -> np.ndarray:
        return self.truth.T_world_ur5_base @ self.ur5.true_tool_pose() @ self.truth.T_tool0_gripper

    def T_world_finger(self, finger: str) -> np.ndarray:
        return self.T_world_gripper() @ T_gripper_finger(self.truth.gripper, finger, self.gripper.width_m)

    def _finger_pose_source(self, finger: str):
        return lambda: self.T_world_finger(finger)

    def T_world_camera(self) -> np.ndarray:
        return self.truth.T_world_panda_base @ self.panda.true_tool_pose() @ self.truth.T_flange_camera

    def __enter__(self):
        for device in self.devices:
            device.connect()
        return self

    def __exit__(self, *exc):
        for device in reversed(self.devices):
            device.close()
