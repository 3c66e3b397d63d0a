"""The simulated calibration setup for ``cell calibrate --sim`` and ``cell bench calibration``.

A scene with one object on the table, clamped (``sim_fakes.world.calibration_scene``), a
ChArUco board printed on a plate beside it, the camera's 720p colour stream, and the sim's
noise as issue 17 states it: the camera's depth model as configured (1-2 mm at these ranges,
Azure-Kinect-like dropout), kinematic noise on the reported arm poses, and a true camera mount
off the configured one by up to 2 cm / 5 deg (``simulation.perturbation.camera_mount_offset``).
The other mounts keep no perturbation here: the in situ method calibrates the camera against
the UR5's world, and a wrong Panda base would be scored as a camera error it cannot see.
"""

import numpy as np

from calibration.grid import board_image
from calibration.se3 import exp_se3
from config.schema import Pose
from controller.assembly.sim_direct import DirectSimCell
from core.transforms import to_xyz_rpy
from sim_fakes.world.calibration_scene import box_target, clamp_target, colour_camera, place_board

KINEMATIC_NOISE = (0.0003, np.radians(0.02))  # issue 17: 0.3 mm / 0.02 deg
START_ERROR = (0.02, 5.0)  # the start extrinsic is off by up to 2 cm and 5 deg
# "box": a box of random size (flat faces and edges); the rest are the scene's categories.
OBJECTS = ("box", "detergent_bottle", "spray_bottle", "mug")


def mount_offset(rng: np.random.Generator, max_m: float, max_deg: float) -> np.ndarray:
    """A rigid offset of random direction, its size drawn uniformly up to ``max_m`` and ``max_deg``."""
    axis, shift = rng.normal(size=3), rng.normal(size=3)
    return exp_se3(np.concatenate([axis / np.linalg.norm(axis) * np.radians(rng.uniform(0, max_deg)),
                                   shift / np.linalg.norm(shift) * rng.uniform(0, max_m)]))


def calibration_config(base, *, category: str, offset: np.ndarray | None, kinematic_noise=KINEMATIC_NOISE,
                       material: str = "opaque"):
    """``base`` with a single clamped-object scene, the issue's kinematic noise and the camera mount offset."""
    cfg = base.model_copy(deep=True)
    sim = cfg.simulation
    sim.clutter_count, sim.resting_on_target, sim.leaning_on_target = 0, 0, 0
    sim.target_category = "bottle" if category == "box" else category  # the box replaces it (CalibrationSimCell)
    sim.material_weights = {"opaque": 0.0, "transparent": 0.0, "specular": 0.0} | {material: 1.0}
    sim.perturbation.translation_m = sim.perturbation.rotation_rad = 0.0
    sim.kinematic_noise.position_m, sim.kinematic_noise.rotation_rad = kinematic_noise
    if offset is not None:
        xyz, rpy = to_xyz_rpy(offset)
        sim.perturbation.camera_mount_offset = Pose(xyz=[float(v) for v in xyz], rpy=[float(v) for v in rpy])
    return cfg


class CalibrationSimCell(DirectSimCell):
    """The in-process simulated cell with the calibration setup and the colour stream (``colour``)."""

    def __init__(self, config, seed: int, *, box: bool = True):
        super().__init__(config, seed)
        spec = config.calibration.board
        if box:
            box_target(self.sim.world, np.random.default_rng([seed, 17]))
        clamp_target(self.sim.world)
        place_board(self.sim.world, board_image(spec), spec.squares_x * spec.square_m, spec.squares_y * spec.square_m,
                    spec.centre_xy)
        self.colour = colour_camera(self.sim, spec.colour_width, spec.colour_height, spec.colour_fx, spec.colour_fy,
                                    supersample=spec.supersample, pixel_noise=spec.pixel_noise)
