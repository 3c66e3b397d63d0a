"""The grid baseline's views: the Panda looks at the ChArUco board from spread poses.

Wiring only: ``planning.views`` reaches the poses, ``calibration.plan.spread`` chooses them,
``calibration.grid`` detects the board and solves the hand-eye problem. ``colour`` is the
camera's colour stream at its own resolution (``capture() -> (H, W, 3) uint8``, ``K()``).
"""

import numpy as np

from calibration.grid import BoardPose, detect_board
from calibration.plan import in_view, spread
from controller.phases.calibrate.views import within_envelope
from planning.views import view_candidates

ELEVATION_DEG = (50.0, 80.0)  # steeper views than the object's: the board lies flat
CANDIDATES_PER_RADIUS = 12


def board_corners(spec) -> np.ndarray:
    """(4,3) world corners of the board lying at ``spec.centre_xy``."""
    w, h = spec.squares_x * spec.square_m / 2, spec.squares_y * spec.square_m / 2
    cx, cy = spec.centre_xy
    return np.array([[cx + sx * w, cy + sy * h, 0.0] for sx in (-1, 1) for sy in (-1, 1)])


def plan_board_views(dev, spec, rng) -> list:
    """Reachable views in the envelope that see the whole board, farthest-first over directions and distances."""
    centre = np.array([*spec.centre_xy, 0.0])
    K = np.array([[spec.colour_fx, 0, (spec.colour_width - 1) / 2], [0, spec.colour_fy, (spec.colour_height - 1) / 2],
                  [0, 0, 1.0]])
    size = (spec.colour_width, spec.colour_height)
    corners = board_corners(spec)
    pool = []
    for radius in spec.view_radii_m:
        pool += [v for v in view_candidates(centre, radius_m=radius, n=CANDIDATES_PER_RADIUS, rng=rng,
                                            model=dev.panda.model, T_world_base=dev.T_world_panda_base,
                                            T_flange_camera=dev.T_flange_camera, q_seed=dev.panda.joint_state().q,
                                            elevation_deg=ELEVATION_DEG)
                 if all(in_view(v.T_world_camera, c, K, size, margin=0.03) for c in corners)
                 and within_envelope(dev.panda, v.q)]
    features = np.array([np.concatenate([v.T_world_camera[:3, 3] - centre, 0.3 * v.T_world_camera[:3, 0]])
                         for v in pool]).reshape(-1, 6)
    return [pool[i] for i in spread(features, len(pool))]


def board_view(dev, colour, spec, q) -> tuple[np.ndarray, BoardPose | None]:
    """Move there, capture colour; (T_base_flange as the Panda reports it, the board's pose or None)."""
    dev.panda.move_joints(q)
    image = colour.capture()
    return dev.panda.tool_pose().T_base_tool, detect_board(image, colour.K(), spec)
