"""True geometry apart from nominal: seeded, configured, and only the simulation uses it."""

import numpy as np

from sim_fakes.world import true_geometry
from sim_fakes.world.truth import nominal_poses


def test_true_geometry_is_drawn_from_the_nominal_config(sim_config):
    truth = true_geometry(sim_config, seed=3)
    offsets = truth.offsets_from(sim_config)
    for name in nominal_poses(sim_config):
        assert 0.0 < offsets[name]["mm"] < 5.0 and 0.0 < offsets[name]["deg"] < 1.0, name
    assert truth.gripper.finger_root_z_m != sim_config.gripper.finger_root_z_m
    again = true_geometry(sim_config, seed=3)
    np.testing.assert_array_equal(again.T_flange_camera, truth.T_flange_camera)
    assert not np.array_equal(true_geometry(sim_config, seed=4).T_flange_camera, truth.T_flange_camera)


def test_larger_perturbations_for_calibration_trials(sim_config):
    config = sim_config.model_copy(deep=True)
    config.simulation.perturbation = config.simulation.perturbation.model_copy(
        update={"translation_m": 0.005, "rotation_rad": np.radians(1.0)})
    small = true_geometry(sim_config, 3).offsets_from(sim_config)["T_flange_camera"]
    large = true_geometry(config, 3).offsets_from(config)["T_flange_camera"]
    assert large["mm"] > 5 * small["mm"] and large["deg"] > 5 * small["deg"]


def test_the_simulated_camera_sits_at_the_true_mount(sim_config):
    from sim_fakes.world import SimCell

    cell = SimCell(sim_config, seed=2)
    with cell:
        nominal = (sim_config.geometry.T_world_panda_base.matrix() @ cell.panda.tool_pose().T_base_tool
                   @ sim_config.panda.T_flange_camera.matrix())
        offset = np.linalg.norm(cell.T_world_camera()[:3, 3] - nominal[:3, 3])
    assert 1e-5 < offset < 0.01  # perturbed, so calibration has something to find
