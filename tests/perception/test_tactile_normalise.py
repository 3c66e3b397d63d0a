"""Normalisation per sensor type, taxel axes, and taxels to world contacts."""

import numpy as np
import pytest

from config.hand_geometry import T_gripper_finger, taxel_layout
from core.errors import PerceptionError
from core.transforms import apply, from_xyz_rpy
from perception.tactile.contacts import finger_pose, world_contacts
from perception.tactile.normalise import (finger_to_sensor, normaliser_for, pad_rotation, sensor_to_finger,
                                          taxel_rotations)


@pytest.fixture()
def xela(sim_config):
    return next(s for s in sim_config.tactile if s.kind == "xela")


@pytest.fixture()
def contactile(sim_config):
    return next(s for s in sim_config.tactile if s.kind == "contactile")


@pytest.mark.parametrize("face", ["inner", "outer", "tip"])
def test_pad_axes_are_right_handed_and_z_points_into_the_pad(face, sim_config, xela):
    R = pad_rotation(face)
    assert np.allclose(R.T @ R, np.eye(3)) and np.isclose(np.linalg.det(R), 1.0)
    layout = taxel_layout(xela, sim_config.gripper.finger)
    normal = layout.normals[layout.pad_taxels(face)[0]]
    assert np.allclose(R[:, 2], -normal)  # a press (force along -normal) reads positive z


def test_rotations_follow_the_layout_order(sim_config, xela):
    layout = taxel_layout(xela, sim_config.gripper.finger)
    R = taxel_rotations(xela)
    assert R.shape == (layout.count, 3, 3)
    assert np.allclose(R[:, :, 2], -layout.normals)
    f = np.random.default_rng(0).normal(size=(layout.count, 3))
    assert np.allclose(sensor_to_finger(R, finger_to_sensor(R, f)), f)


def test_xela_counts_become_newtons_relative_to_the_baseline(sim_config, xela):
    n = normaliser_for(xela)
    rng = np.random.default_rng(1)
    rest = 0x8000 + rng.integers(-400, 400, (n.count, 3)).astype(float)
    n.fit(rest[None] + rng.normal(0, 1, (50, n.count, 3)))
    forces, normalised = n(rest)
    assert np.abs(forces).max() < 0.01 and np.allclose(normalised, 1.0, atol=0.01)
    pressed = rest.copy()
    pressed[3, 2] += 0.5 * xela.counts_per_n[2]  # 0.5 N along the normal axis
    forces, normalised = n(pressed)
    layout = taxel_layout(xela, sim_config.gripper.finger)
    assert np.allclose(forces[3], -0.5 * layout.normals[3], atol=0.01)
    assert normalised[3] == pytest.approx(1.0 + 0.5 / xela.force_ref_n, abs=0.01)
    assert np.flatnonzero(normalised >= xela.tau_f).tolist() == [3]


def test_contactile_is_already_in_newtons(contactile):
    n = normaliser_for(contactile)
    n.fit(np.full((10, n.count, 3), 0.02))  # residual offset after the hardware bias
    values = np.full((n.count, 3), 0.02)
    values[0] = [0.02, 0.02, 1.02]  # 1 N of press on top of the residual offset
    forces, normalised = n(values)
    assert normalised[0] == pytest.approx(2.0) and np.allclose(normalised[1:], 1.0)


def test_invalid_and_non_finite_taxels_read_as_rest(xela):
    n = normaliser_for(xela)
    n.fit(np.full((5, n.count, 3), 32768.0))
    values = np.full((n.count, 3), 32768.0 + 5000)  # everything pressed hard
    values[0, 1] = np.nan
    values[1, 2] = np.inf
    valid = np.ones(n.count, bool)
    valid[2] = False
    forces, normalised = n(values, valid)
    assert np.all(normalised[:3] == 1.0) and np.all(forces[:3] == 0.0)
    assert np.all(normalised[3:] > xela.tau_f)


def test_baseline_ignores_missing_samples_and_refuses_bad_shapes(xela):
    n = normaliser_for(xela)
    with pytest.raises(PerceptionError, match="baseline"):
        n(np.zeros((n.count, 3)))
    samples = np.full((4, n.count, 3), 100.0)
    samples[0, 0] = np.nan
    samples[:, 1] = np.nan  # never valid: stays at rest forever
    n.fit(samples)
    assert np.allclose(n.baseline[0], 100.0)
    _, normalised = n(np.full((n.count, 3), 5000.0))
    assert normalised[1] == 1.0 and normalised[0] > 1.1
    with pytest.raises(PerceptionError):
        n.fit(np.zeros((3, n.count + 1, 3)))
    with pytest.raises(PerceptionError):
        n(np.zeros((n.count, 2)))
    with pytest.raises(PerceptionError):
        normaliser_for(xela, units="volts")


def test_world_contacts_place_taxels_from_tool_pose_mount_and_opening(sim_config, xela):
    gripper = sim_config.gripper
    layout = taxel_layout(xela, gripper.finger)
    T_world_tool0 = from_xyz_rpy([0.1, -0.2, 0.4], [np.pi, 0.1, 0.3])
    T_tool0_gripper = from_xyz_rpy([0.0, 0.0, 0.01], [0.0, 0.0, 0.5])
    normalised = np.ones(layout.count)
    hit = layout.pad_taxels("outer")[:3]
    normalised[hit] = 1.5
    forces = np.zeros((layout.count, 3))
    forces[hit] = -layout.normals[hit] * 0.5
    c = world_contacts(forces, normalised, layout, T_world_tool0=T_world_tool0, T_tool0_gripper=T_tool0_gripper,
                       gripper=gripper, opening_m=0.08, tau_f=1.1, t_ns=42)
    T_world_finger = T_world_tool0 @ T_tool0_gripper @ T_gripper_finger(gripper, "left", 0.08)
    assert c.taxels.tolist() == hit.tolist() and c.t_ns == 42 and c.sensor == "xela"
    assert np.allclose(c.points, apply(T_world_finger, layout.positions[hit]))
    assert np.allclose(c.forces_n, 0.5)
    # a position a hair beyond the stroke (quantised gripper reading) is clipped, not an error
    T = finger_pose(T_world_tool0, T_tool0_gripper, gripper, "left", gripper.stroke_m + 1e-4)
    assert np.allclose(T, T_world_tool0 @ T_tool0_gripper @ T_gripper_finger(gripper, "left", gripper.stroke_m))
