"""Grasps in the simulated cell: the jaws stop on the surface with the pads' compliance, a firm
grasp carries the object, a weak one slips, and a thin rod between the probe rows is found."""

import numpy as np
import pytest

from drivers.interfaces import ObjectDetection
from tests.sim_helpers import bare_cell, box_object, gripper_down_at, plate_on_pedestal

BOX_M = 0.040


def _grasp_cell(sim_config, size, **contact):
    box = box_object("box", size, (0.10, -0.15))
    params = sim_config.simulation.contact.model_copy(update=contact)
    return bare_cell(sim_config, [box], contact=params)


def _over_box(cell, z_gripper):
    return gripper_down_at(cell, [0.10, -0.15, z_gripper])  # jaws close along world y


def _grasp_height(cell, box_h):
    g = cell.truth.gripper
    return box_h - 0.01 + g.finger_root_z_m + g.finger.length  # fingertips 1 cm above the table


def test_a_firm_grasp_squeezes_the_pads_and_carries_the_object(sim_config):
    with _grasp_cell(sim_config, (0.03, BOX_M, 0.05)) as cell:
        cell.gripper.activate()
        xela = cell.tactile[0]
        xela.start()
        cell.ur5.move_pose(_over_box(cell, 0.30))
        xela.bias(samples=10)
        z = cell.truth.gripper.finger_root_z_m + cell.truth.gripper.finger.length + 0.01
        cell.ur5.move_pose(_over_box(cell, z), linear=True)
        status = cell.gripper.move(0.0, 0.1, 20.0)
        assert status.object_detection == ObjectDetection.CONTACT_CLOSING
        assert BOX_M - 0.003 < status.width_m < BOX_M - 1e-5  # sunk into the pads, not stopped on the surface
        inner = xela.layout.pad_taxels("inner")
        frame = xela.latest()
        assert frame.normalised[inner].max() >= xela.config.tau_f
        assert 0.5 < np.linalg.norm(frame.forces[inner], axis=1).sum() < 3.0 * len(inner)
        z0 = cell.world.object("box").T_world_object[2, 3]
        cell.ur5.move_pose(_over_box(cell, z + 0.10), linear=True)
        assert cell.world.object("box").T_world_object[2, 3] - z0 == pytest.approx(0.10, abs=0.002)
        assert cell.gripper.status().object_detection == ObjectDetection.CONTACT_CLOSING
        cell.gripper.move(cell.gripper.stroke_m, 0.1, 20.0)  # release: set down on the table below
        assert cell.world.object("box").world_bounds()[0][2] == pytest.approx(0.0, abs=1e-6)


def test_a_weak_grasp_slips_and_the_gripper_says_so(sim_config):
    with _grasp_cell(sim_config, (0.03, BOX_M, 0.05), object_density_kg_m3=60000.0) as cell:  # 3.6 kg
        cell.gripper.activate()
        z = cell.truth.gripper.finger_root_z_m + cell.truth.gripper.finger.length + 0.01
        cell.ur5.move_pose(_over_box(cell, 0.30))
        cell.ur5.move_pose(_over_box(cell, z), linear=True)
        assert cell.gripper.move(0.0, 0.1, 5.0).object_detection == ObjectDetection.CONTACT_CLOSING
        before = cell.world.object("box").T_world_object.copy()
        cell.ur5.move_pose(_over_box(cell, z + 0.10), linear=True)
        np.testing.assert_array_equal(cell.world.object("box").T_world_object, before)  # it stayed
        status = cell.gripper.status()
        assert status.object_detection == ObjectDetection.AT_POSITION and status.width_m == pytest.approx(0.0)


def test_a_thin_rod_between_the_probe_rows_is_gripped(sim_config):
    with _grasp_cell(sim_config, (0.008, 0.008, 0.12)) as cell:
        cell.gripper.activate()
        z = cell.truth.gripper.finger_root_z_m + cell.truth.gripper.finger.length + 0.02
        cell.ur5.move_pose(_over_box(cell, 0.35))
        cell.ur5.move_pose(_over_box(cell, z), linear=True)
        status = cell.gripper.move(0.0, 0.1, 20.0)
        assert status.object_detection == ObjectDetection.CONTACT_CLOSING
        assert 0.006 < status.width_m < 0.008


def test_a_thin_lid_pinched_by_its_edge_is_held_and_lifted_off_its_support(sim_config):
    """A 4 mm plate on a pedestal, its edges pinched 2 mm deep at 10 N: the pads' samples lie nearer the
    plate's top or bottom face than its edge, and their depth, read to that face, never built the set
    force, so the jaws slid over the edge (they closed to 0 mm). Pressed along the pad's normal, the edge
    is held; lifted, the plate no longer rests on the pedestal, and does not fall when that is moved."""
    from sim_fakes.world.physics import release_dependents

    pedestal, plate = plate_on_pedestal((0.08, 0.06), 0.004)
    with bare_cell(sim_config, [pedestal, plate]) as cell:
        cell.gripper.activate()
        cell.gripper.move(0.09, 0.1, 20.0)
        g = cell.truth.gripper
        above_tips = g.finger_root_z_m + g.finger.length
        cell.ur5.move_pose(gripper_down_at(cell, [0.10, -0.12, 0.20 + above_tips]))
        cell.ur5.move_pose(gripper_down_at(cell, [0.10, -0.12, 0.1025 + above_tips]), linear=True)
        status = cell.gripper.move(0.0, 0.1, 10.0)
        assert status.object_detection == ObjectDetection.CONTACT_CLOSING and 0.055 < status.width_m < 0.06
        cell.ur5.move_pose(gripper_down_at(cell, [0.10, -0.12, 0.20 + above_tips]), linear=True)
        lifted = cell.world.object("plate")
        assert lifted.T_world_object[2, 3] > 0.19 and lifted.relation == "lifted_from:pedestal"
        assert release_dependents(cell.world, cell.world.object("pedestal")) == []
