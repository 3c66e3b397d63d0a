"""Contact with consequences: the simulated arms stop on hard contact, feel light contact,
and push the objects they press."""

import numpy as np
import pytest

from core.errors import SafetyStop
from core.polygons import convex_footprint, intersection_area
from core.transforms import apply
from drivers.interfaces import SafetyState
from tests.sim_helpers import bare_cell, box_object, fingertip_z, gripper_down_at, plate_on_pedestal

FREE_XY = (0.0, -0.25)


def _footprint(obj) -> np.ndarray:
    verts = np.vstack([apply(obj.T_world_object, p.vertices) for p in obj.shape.parts])
    return convex_footprint(verts[:, :2])  # on the UR5's side of the table, clear of the objects placed here


def _tip_height_pose(cell, xy, tip_z):
    """Flange pose putting the fingertips at ``tip_z`` (world) above ``xy``."""
    g = cell.truth.gripper
    return gripper_down_at(cell, [xy[0], xy[1], tip_z + g.finger_root_z_m + g.finger.length])


@pytest.fixture()
def cell(sim_config):
    with bare_cell(sim_config, [box_object("box", (0.05, 0.05, 0.05), (0.15, -0.1))]) as c:
        c.gripper.activate()
        c.gripper.move(0.0, 0.1, 20.0)
        yield c


def test_a_move_through_the_table_protective_stops(cell):
    cell.ur5.move_pose(_tip_height_pose(cell, FREE_XY, 0.05))
    with pytest.raises(SafetyStop, match=r"protective stop: .*finger pressed table .* above the 50 N limit"):
        cell.ur5.move_pose(_tip_height_pose(cell, FREE_XY, -0.06), linear=True)
    assert cell.ur5.safety_state() == SafetyState.PROTECTIVE_STOP
    assert fingertip_z(cell) > -0.004  # it stopped at the table, not 60 mm below
    with pytest.raises(SafetyStop, match="recover before moving"):
        cell.ur5.move_pose(_tip_height_pose(cell, FREE_XY, 0.05))
    cell.ur5.recover()
    cell.ur5.move_pose(_tip_height_pose(cell, FREE_XY, 0.05), linear=True)  # backing off is allowed


def test_light_contact_is_allowed_and_felt(cell):
    cell.ur5.move_pose(_tip_height_pose(cell, FREE_XY, 0.02))
    xela = cell.tactile[0]
    xela.start()
    xela.bias(samples=10)
    cell.ur5.move_pose(_tip_height_pose(cell, FREE_XY, -0.0003), linear=True)
    assert cell.ur5.safety_state() == SafetyState.NORMAL
    force = cell.ur5.contact_force_base()
    assert 0.5 < np.linalg.norm(force) < 50.0
    assert force[2] > 0  # the table pushes the arm up (base z is world z)
    assert xela.latest().normalised[xela.layout.pad_taxels("tip")].max() >= xela.config.tau_f


def test_servo_steps_are_checked_too(cell):
    cell.ur5.move_pose(_tip_height_pose(cell, FREE_XY, 0.002))
    q = cell.ur5.joint_state().q
    target = cell.ur5.model.ik(_tip_height_pose(cell, FREE_XY, -0.03), q_seed=q).q
    with pytest.raises(SafetyStop, match="protective stop"):
        for s in np.linspace(0, 1, 400)[1:]:
            cell.ur5.servo_joints(q + s * (target - q))
    assert fingertip_z(cell) > -0.004


def test_a_push_moves_only_the_pushed_object(sim_config):
    pushed = box_object("pushed", (0.05, 0.05, 0.05), (0.10, -0.15))
    bystander = box_object("bystander", (0.05, 0.05, 0.05), (-0.10, -0.15))
    with bare_cell(sim_config, [pushed, bystander]) as cell:
        cell.gripper.activate()
        cell.gripper.move(0.0, 0.1, 20.0)
        before = {o.name: o.T_world_object.copy() for o in cell.world.objects}
        start = (0.10, -0.25)  # beside the pushed box, on the UR5's side
        cell.ur5.move_pose(_tip_height_pose(cell, start, 0.06))
        cell.ur5.move_pose(_tip_height_pose(cell, start, 0.01), linear=True)
        cell.ur5.move_pose(_tip_height_pose(cell, (0.10, -0.16), 0.01), linear=True)  # 9 cm towards +y
        assert cell.ur5.safety_state() == SafetyState.NORMAL
        moved = cell.world.object("pushed").T_world_object[:3, 3] - before["pushed"][:3, 3]
        assert moved[1] > 0.02 and abs(moved[2]) < 1e-6  # slid along the push, on the table
        np.testing.assert_array_equal(cell.world.object("bystander").T_world_object, before["bystander"])
        np.testing.assert_array_equal(cell.world.object("table").T_world_object, before["table"])


def test_a_tall_thin_object_topples_and_what_rests_on_a_moved_object_falls(sim_config):
    from core.transforms import make_T
    from sim_fakes.world import SimObject, make_shape

    post = box_object("post", (0.02, 0.02, 0.20), (0.10, -0.12))
    base = box_object("base", (0.06, 0.06, 0.04), (-0.10, -0.12))
    lid_shape = make_shape("box", np.random.default_rng(0), scale_range=None, size_x=0.05, size_y=0.05, size_z=0.01)
    lid = SimObject("lid", "clutter", lid_shape, "opaque", np.ones(3), make_T(np.eye(3), [-0.10, -0.12, 0.04]),
                    relation="resting_on:base")
    with bare_cell(sim_config, [post, base, lid]) as cell:
        cell.gripper.activate()
        cell.gripper.move(0.0, 0.1, 20.0)
        cell.ur5.move_pose(_tip_height_pose(cell, (0.10, -0.20), 0.20))
        cell.ur5.move_pose(_tip_height_pose(cell, (0.10, -0.20), 0.15), linear=True)
        cell.ur5.move_pose(_tip_height_pose(cell, (0.10, -0.10), 0.15), linear=True)  # high on the post
        lo, hi = cell.world.object("post").world_bounds()
        assert hi[2] - lo[2] < 0.05 and abs(lo[2]) < 1e-6  # it lies on the table now
        cell.ur5.move_pose(_tip_height_pose(cell, (-0.10, -0.20), 0.10))
        cell.ur5.move_pose(_tip_height_pose(cell, (-0.10, -0.20), 0.01), linear=True)
        cell.ur5.move_pose(_tip_height_pose(cell, (-0.10, -0.15), 0.01), linear=True)  # push the base
        lo, _ = cell.world.object("lid").world_bounds()
        assert abs(lo[2]) < 1e-6 and cell.world.object("lid").relation == "fallen_from:base"


def test_the_panda_stops_with_a_reflex_on_contact(sim_config):
    from core.transforms import look_at

    with bare_cell(sim_config, [box_object("box", (0.05, 0.05, 0.05), (0.3, 0.3))]) as cell:
        T_base_world = np.linalg.inv(cell.truth.T_world_panda_base)
        T_cam = look_at([0.0, 0.2, 0.15], [0.0, 0.2, -1.0], up=(0.0, 1.0, 0.0))
        flange = T_base_world @ T_cam @ np.linalg.inv(cell.truth.T_flange_camera)
        cell.panda.move_pose(flange)
        T_low = T_cam.copy()
        T_low[2, 3] = -0.03
        with pytest.raises(SafetyStop, match="collision reflex: .* above the 20 N limit"):
            cell.panda.move_pose(T_base_world @ T_low @ np.linalg.inv(cell.truth.T_flange_camera), linear=True)
        assert cell.panda.safety_state() == SafetyState.PROTECTIVE_STOP
        assert cell.T_world_camera()[2, 3] > 0.0


def test_a_plate_pushed_off_its_pedestal_falls_to_the_table(sim_config):
    """A 6 mm plate lying on a pedestal, swept at mid-thickness until its centre passes the pedestal's edge:
    it falls to the table (before, a pushed object kept its height and floated beside its support)."""
    pedestal, plate = plate_on_pedestal((0.08, 0.08), 0.006)
    with bare_cell(sim_config, [pedestal, plate]) as cell:
        cell.gripper.activate()
        cell.gripper.move(0.0, 0.1, 20.0)
        cell.ur5.move_pose(_tip_height_pose(cell, (0.10, -0.20), 0.15))
        cell.ur5.move_pose(_tip_height_pose(cell, (0.10, -0.20), 0.1035), linear=True)
        cell.ur5.move_pose(_tip_height_pose(cell, (0.10, -0.05), 0.1035), linear=True)
        assert cell.ur5.safety_state() == SafetyState.NORMAL
        fallen = cell.world.object("plate")
        lo, hi = fallen.world_bounds()
        assert abs(lo[2]) < 1e-6 and hi[2] < 0.01 and fallen.relation == "fallen_from:pedestal"
        assert fallen.T_world_object[1, 3] > -0.10  # it went the way it was pushed before it fell
        np.testing.assert_array_equal(cell.world.object("pedestal").T_world_object[:3, 3], [0.10, -0.12, 0.0])
        # It tipped over the edge and lies beside the pedestal (dropped where its centre crossed the edge,
        # half of it lay inside the pedestal).
        assert intersection_area(_footprint(fallen), _footprint(cell.world.object("pedestal"))) == 0.0


def test_a_slab_pushed_off_what_it_leans_on_falls_flat_beside_it(sim_config):
    """A board leaning on a box, pushed sideways at its foot until it no longer touches the box: it falls
    to the table beside the box (before, it slid on standing tilted in the air, leaning on nothing)."""
    from sim_fakes.world import SimObject, make_shape
    from sim_fakes.world.physics import push
    from sim_fakes.world.scene import SceneBuilder
    from tests.sim_helpers import world_with

    post = box_object("post", (0.06, 0.06, 0.20), (0.0, -0.10))
    shape = make_shape("flat_box", np.random.default_rng(0), size_x=0.16, size_y=0.08, thickness=0.015)
    lo, hi = shape.bounds()
    builder = SceneBuilder(sim_config.simulation, sim_config.geometry.table, np.random.default_rng(0))
    T = builder._lean_pose(post, shape, post.T_world_object[:3, 3], np.array([1.0, 0.0, 0.0]), 0.08,
                           hi[2] - lo[2], hi[0] - lo[0])
    board = SimObject("board", "clutter", shape, "opaque", np.ones(3), T, relation="leaning_on:post")
    world = world_with(post, board)
    y0 = board.world_bounds()[0][1]
    for _ in range(60):  # a finger at its foot pressing it along +y, 5 mm a step, harder than it holds
        push(world, board, np.array([0.0, 1.0, 0.0]), 0.005, 50.0, 0.015, friction=0.4, density=500.0)
        if board.relation != "leaning_on:post":
            break
    lo, hi = board.world_bounds()
    assert board.relation == "fallen_from:post" and abs(lo[2]) < 1e-6 and hi[2] < 0.03  # lying flat
    assert intersection_area(_footprint(board), _footprint(post)) == 0.0
    assert lo[1] > y0  # it went the way it was pushed
