"""simulation.kinematic_noise: the arms report noisy poses, the world uses the true ones."""

import numpy as np

from calibration.se3 import pose_error
from config.loader import load_config, shipped_path
from sim_fakes.world import SimCell


def test_reported_poses_are_noisy_steady_and_the_world_uses_the_truth():
    cfg = load_config(shipped_path("sim"))
    assert cfg.simulation.kinematic_noise.position_m == 0.0  # off by default: other tests see exact poses
    cfg.simulation.kinematic_noise.position_m, cfg.simulation.kinematic_noise.rotation_rad = 0.0003, np.radians(0.02)
    with SimCell(cfg, 0) as cell:
        reported, true = cell.panda.tool_pose().T_base_tool, cell.panda.true_tool_pose()
        err_m, err_deg = pose_error(reported, true)
        assert 1e-6 < err_m < 3e-3 and 0 < err_deg < 0.2
        assert np.array_equal(cell.panda.tool_pose().T_base_tool, reported)  # an arm at rest reports one pose
        expected = cell.truth.T_world_panda_base @ true @ cell.truth.T_flange_camera
        assert np.allclose(cell.T_world_camera(), expected)
