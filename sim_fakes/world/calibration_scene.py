"""A calibration setup in the simulated world: the object immobilised, a printed board on the table.

What a technician does before ``cell calibrate``: clamp the object (it must not move while
the UR5 touches it: ``physics.CLAMPED``) and, for the grid baseline, lay a ChArUco board
flat on the table. The board is a thin plate with the board's image printed on its top
face (``texture.PlanarTexture``); its image comes from the caller (``calibration.grid``),
so that the simulated world does not depend on the calibration code it tests.
"""

import numpy as np

from config.schema import Intrinsics
from core.transforms import make_T
from sim_fakes.world.colour_camera import SimColourCamera
from sim_fakes.world.physics import CLAMPED
from sim_fakes.world.shapes import make_shape
from sim_fakes.world.texture import PlanarTexture
from sim_fakes.world.world import SimObject, World

BOARD_NAME = "charuco_board"
BOARD_THICKNESS_M = 0.003


def box_target(world: World, rng: np.random.Generator, size_ranges=((0.08, 0.14), (0.06, 0.11), (0.10, 0.16))) -> SimObject:
    """Replace the scene's target by a box of random size at the same place and yaw: an object with
    edges and flat faces (a rounded one leaves a turn about its axis barely seen)."""
    old = world.target
    size = [float(rng.uniform(*r)) for r in size_ranges]
    shape = make_shape("box", rng, scale_range=None, size_x=size[0], size_y=size[1], size_z=size[2])
    T = old.T_world_object.copy()
    T[2, 3] = 0.0
    box = SimObject(old.name, "target", shape, old.material, old.colour, T)
    world.objects[world.objects.index(old)] = box
    world.set_pose(box.name, T)
    return box


def clamp_target(world: World) -> None:
    """The target is immobilised on the table: touches press it without moving it."""
    world.target.relation = CLAMPED


def place_board(world: World, image: np.ndarray, width_m: float, height_m: float, centre_xy, yaw_rad: float = 0.0) -> SimObject:
    """A plate of ``width_m`` x ``height_m`` (object x, y) lying at ``centre_xy`` (world, m) with ``image`` printed on top."""
    shape = make_shape("box", np.random.default_rng(0), scale_range=None, size_x=width_m, size_y=height_m,
                       size_z=BOARD_THICKNESS_M)
    c, s = np.cos(yaw_rad), np.sin(yaw_rad)
    T = make_T(np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]]), [centre_xy[0], centre_xy[1], 0.0])
    board = SimObject(BOARD_NAME, "clutter", shape, "opaque", np.array([1.0, 1.0, 1.0]), T, relation=CLAMPED,
                      texture=PlanarTexture(np.asarray(image, np.uint8), width_m, height_m, BOARD_THICKNESS_M))
    world.objects.append(board)
    world.set_pose(BOARD_NAME, T)  # rebuilds the ray-casting scene
    return board


def colour_camera(cell, width: int, height: int, fx: float, fy: float, *, supersample: int, pixel_noise: float) -> SimColourCamera:
    """The camera's colour stream (registered to depth: the same optical frame) at its own resolution."""
    intr = Intrinsics(width=width, height=height, fx=fx, fy=fy, cx=(width - 1) / 2, cy=(height - 1) / 2)
    return SimColourCamera(cell.world, cell.T_world_camera, intr, supersample=supersample, pixel_noise=pixel_noise,
                           seed=cell.seed + 17)
