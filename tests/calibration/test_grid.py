"""The grid baseline on boards rendered by the simulated colour camera: detection, PnP, hand-eye."""

import numpy as np

from calibration.grid import board_image, calibrate_grid, detect_board
from calibration.se3 import exp_se3, pose_error
from config.calibration import CalibrationConfig
from config.loader import load_config, shipped_path
from core.transforms import invert, look_at
from sim_fakes.world import SimCell
from sim_fakes.world.calibration_scene import colour_camera, place_board

SPEC = CalibrationConfig().board
X_TRUE = exp_se3(np.array([0.01, -0.02, 0.03, 0.002, 0.06, 0.045]))
T_WORLD_BASE = exp_se3(np.array([0.0, 0.0, -np.pi / 2, 0.0, 0.6, 0.0]))


def _camera():
    cfg = load_config(shipped_path("sim"))
    cfg.simulation.clutter_count = cfg.simulation.resting_on_target = cfg.simulation.leaning_on_target = 0
    cell = SimCell(cfg, 0)
    place_board(cell.world, board_image(SPEC), SPEC.squares_x * SPEC.square_m, SPEC.squares_y * SPEC.square_m,
                SPEC.centre_xy)
    return colour_camera(cell, SPEC.colour_width, SPEC.colour_height, SPEC.colour_fx, SPEC.colour_fy,
                         supersample=SPEC.supersample, pixel_noise=SPEC.pixel_noise)


def test_rendered_boards_give_the_mount_back():
    cam = _camera()
    centre = np.array([*SPEC.centre_xy, 0.0])
    flanges, found = [], []
    for az, el, r in ((-2.0, 60, 0.40), (-1.2, 70, 0.45), (-0.4, 55, 0.38), (-2.6, 75, 0.50), (-1.6, 50, 0.42)):
        eye = centre + r * np.array([np.cos(np.radians(el)) * np.cos(az), np.cos(np.radians(el)) * np.sin(az),
                                     np.sin(np.radians(el))])
        T_wc = look_at(eye, centre)
        flanges.append(invert(T_WORLD_BASE) @ T_wc @ invert(X_TRUE))
        found.append(detect_board(cam.render(T_wc), cam.K(), SPEC))
    assert all(f is not None and f.corners >= 20 and f.reprojection_px < 0.5 for f in found)
    result = calibrate_grid(flanges, found, np.eye(4))
    err_m, err_deg = pose_error(result.T, X_TRUE)
    # PnP on a 720p image at 0.4-0.5 m leaves about a millimetre (the board is ideal: no blur, exact intrinsics)
    assert result.ok and err_m < 2e-3 and err_deg < 0.15, (err_m, err_deg)
    assert set(result.alternatives) == {"TSAI", "PARK", "HORAUD", "ANDREFF", "DANIILIDIS"}


def test_a_board_out_of_view_keeps_the_previous_mount():
    cam = _camera()
    T_away = look_at(np.array([0.0, 0.3, 0.5]), np.array([0.6, -0.4, 0.0]))  # looking beside the board
    assert detect_board(cam.render(T_away), cam.K(), SPEC) is None
    previous = exp_se3(np.array([0, 0, 0, 0.0, 0.06, 0.045]))
    result = calibrate_grid([np.eye(4)] * 3, [None] * 3, previous)
    assert not result.ok and np.array_equal(result.T, previous)
    assert "detected in 0 of 3 views" in result.problems[0] and "in view" in result.problems[0]
