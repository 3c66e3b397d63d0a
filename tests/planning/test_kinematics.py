"""Kinematic models: FK against independent DH code, Jacobians, IK, limits, collision."""

import numpy as np
import pytest

from core.errors import ConfigError, PlanningError, SafetyStop
from core.transforms import make_T, rotation_angle
from planning.kinematics import Box, load_ur5, table_box

PI = np.pi
UR5_HOME = np.array([0.0, -PI / 2, PI / 2, -PI / 2, -PI / 2, 0.0])  # tool down, in front
PANDA_READY = np.array([0.0, -PI / 4, 0.0, -3 * PI / 4, 0.0, PI / 2, PI / 4])


# -- independent reference kinematics (written from the vendors' tables, not the URDF) --
def _rz(t):
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def _rx(t):
    c, s = np.cos(t), np.sin(t)
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])


def _tr(x, y, z):
    T = np.eye(4)
    T[:3, 3] = x, y, z
    return T


def ur5_dh_fk(q):
    """Standard DH: T_i = Rz(q) Tz(d) Tx(a) Rx(alpha), UR's published UR5 table."""
    d = [0.089159, 0, 0, 0.10915, 0.09465, 0.0823]
    a = [0, -0.425, -0.39225, 0, 0, 0]
    alpha = [PI / 2, 0, 0, PI / 2, -PI / 2, 0]
    T = np.eye(4)
    for i in range(6):
        T = T @ _rz(q[i]) @ _tr(0, 0, d[i]) @ _tr(a[i], 0, 0) @ _rx(alpha[i])
    return T


def panda_mdh_fk(q):
    """Modified (Craig) DH: T_i = Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(q) Tz(d), Franka's table."""
    a = [0, 0, 0, 0.0825, -0.0825, 0, 0.088]
    d = [0.333, 0, 0.316, 0, 0.384, 0, 0]
    alpha = [0, -PI / 2, PI / 2, PI / 2, -PI / 2, PI / 2, PI / 2]
    T = np.eye(4)
    for i in range(7):
        T = T @ _rx(alpha[i]) @ _tr(a[i], 0, 0) @ _rz(q[i]) @ _tr(0, 0, d[i])
    return T @ _tr(0, 0, 0.107)


def _random_q(model, rng, n):
    return rng.uniform(model.q_min, model.q_max, size=(n, model.n_dof))


# -- model and frames ---------------------------------------------------------------------
def test_models_expose_names_frames_and_urdf_limits(ur5, panda):
    assert ur5.n_dof == 6 and ur5.base_frame == "base" and ur5.tool_frame == "tool0"
    assert ur5.joint_names[0] == "shoulder_pan_joint" and ur5.joint_names[-1] == "wrist_3_joint"
    np.testing.assert_allclose(ur5.q_max, 2 * PI)
    np.testing.assert_allclose(ur5.dq_max, PI)
    assert panda.n_dof == 7 and panda.base_frame == "panda_link0" and panda.tool_frame == "panda_flange"
    np.testing.assert_allclose(panda.q_min, [-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973])
    np.testing.assert_allclose(panda.q_max, [2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973])
    np.testing.assert_allclose(panda.dq_max, [2.175] * 4 + [2.61] * 3)


def test_each_load_gives_its_own_model(ur5):
    assert load_ur5() is not load_ur5()  # own Pinocchio data: safe to use one per thread


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_ur5_fk_matches_standard_dh(ur5, seed):
    for q in _random_q(ur5, np.random.default_rng(seed), 25):
        np.testing.assert_allclose(ur5.fk(q), ur5_dh_fk(q), atol=1e-12)


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_panda_fk_matches_modified_dh(panda, seed):
    for q in _random_q(panda, np.random.default_rng(seed), 25):
        np.testing.assert_allclose(panda.fk(q), panda_mdh_fk(q), atol=1e-12)


def test_hand_known_poses(ur5, panda):
    # UR5 at zero, in the controller's base frame (what RTDE reports for tool0).
    T = ur5.fk(np.zeros(6))
    np.testing.assert_allclose(T[:3, 3], [-0.81725, -0.19145, -0.005491], atol=1e-9)
    np.testing.assert_allclose(T[:3, :3], [[1, 0, 0], [0, 0, -1], [0, 1, 0]], atol=1e-12)
    # UR5 pointing straight up: z = d1 - a2 - a3 + d5.
    up = ur5.fk([0, -PI / 2, 0, -PI / 2, 0, 0])
    np.testing.assert_allclose(up[:3, 3], [0, -0.19145, 0.089159 + 0.81725 + 0.09465], atol=1e-9)
    # Panda at zero: flange 0.926 m up, 0.088 m forward, pointing down.
    T = panda.fk(np.zeros(7))
    np.testing.assert_allclose(T[:3, 3], [0.088, 0, 0.926], atol=1e-9)
    np.testing.assert_allclose(T[:3, :3], np.diag([1.0, -1.0, -1.0]), atol=1e-12)


def test_fk_of_named_frames_and_frame_poses(ur5):
    poses = ur5.frame_poses(UR5_HOME)
    assert {"base", "shoulder_link", "wrist_3_link", "tool0"} <= set(poses)
    np.testing.assert_allclose(poses["tool0"], ur5.fk(UR5_HOME))
    np.testing.assert_allclose(ur5.fk(UR5_HOME, "base"), np.eye(4))
    with pytest.raises(ConfigError, match="no frame 'camera'"):
        ur5.fk(UR5_HOME, "camera")


@pytest.mark.parametrize("which", ["ur5", "panda"])
def test_jacobian_matches_finite_differences(which, request):
    model = request.getfixturevalue(which)
    h = 1e-6
    for q in _random_q(model, np.random.default_rng(7), 5):
        J = model.jacobian(q)
        assert J.shape == (6, model.n_dof)
        for i in range(model.n_dof):
            dq = np.zeros(model.n_dof)
            dq[i] = h
            Tp, Tm = model.fk(q + dq), model.fk(q - dq)
            v = (Tp[:3, 3] - Tm[:3, 3]) / (2 * h)
            dR = Tp[:3, :3] @ Tm[:3, :3].T  # rotation in base-frame axes
            w = np.array([dR[2, 1] - dR[1, 2], dR[0, 2] - dR[2, 0], dR[1, 0] - dR[0, 1]]) / (4 * h)
            np.testing.assert_allclose(J[:3, i], v, atol=1e-6)
            np.testing.assert_allclose(J[3:, i], w, atol=1e-6)


# -- inverse kinematics ---------------------------------------------------------------------
@pytest.mark.parametrize("which", ["ur5", "panda"])
def test_ik_round_trip_from_random_reachable_poses(which, request):
    model = request.getfixturevalue(which)
    rng = np.random.default_rng(11)
    for q_true in _random_q(model, rng, 20):
        T = model.fk(q_true)
        for seed in (q_true + rng.normal(0, 0.3, model.n_dof), None):
            r = model.ik(T, seed)
            assert r.success, (q_true, r)
            assert r.pos_err_m < 1e-4 and r.rot_err_rad < 1e-3
            assert model.within_limits(r.q)
            T_got = model.fk(r.q)
            assert np.linalg.norm(T_got[:3, 3] - T[:3, 3]) < 1e-4
            assert rotation_angle(T_got[:3, :3].T @ T[:3, :3]) < 1e-3


def test_ik_keeps_the_seed_branch(ur5):
    q_true = np.array([0.4, -1.2, 1.3, -1.7, -1.5, 0.3])
    r = ur5.ik(ur5.fk(q_true), q_true + 0.05)
    assert r.success and r.seeds_tried == 1
    assert np.abs(r.q - q_true).max() < 1e-3  # the same elbow/wrist branch, not another solution


def test_ik_with_tool_offset(ur5):
    T_tool_tcp = make_T(t=[0.0, 0.02, 0.18])
    q_true = UR5_HOME + [0.2, 0.1, -0.2, 0.1, 0.2, 0.3]
    T_tcp = ur5.fk(q_true) @ T_tool_tcp
    r = ur5.ik(T_tcp, UR5_HOME, tool_offset=T_tool_tcp)
    assert r.success
    np.testing.assert_allclose(ur5.fk(r.q) @ T_tool_tcp, T_tcp, atol=2e-4)


@pytest.mark.parametrize("which", ["ur5", "panda"])
def test_ik_reports_out_of_reach_without_raising(which, request):
    model = request.getfixturevalue(which)
    r = model.ik(make_T(t=[1.6, 0.3, 0.4]), None, n_seeds=4)
    assert not r.success
    assert r.pos_err_m > 0.4  # both arms reach under ~1 m
    assert r.seeds_tried == 5 and r.iterations > 0
    assert model.within_limits(r.q)


def test_ik_is_deterministic_by_default(panda):
    T = panda.fk(PANDA_READY + 0.3)
    a, b = panda.ik(T, -PANDA_READY), panda.ik(T, -PANDA_READY)
    np.testing.assert_array_equal(a.q, b.q)


def test_ik_rejects_bad_input(ur5):
    with pytest.raises(PlanningError, match="T_base_target"):
        ur5.ik(np.full((4, 4), np.nan))
    with pytest.raises(PlanningError, match="q_seed"):
        ur5.ik(ur5.fk(UR5_HOME), [0.0, 1.0])


# -- limits ----------------------------------------------------------------------------------
def test_within_and_check_joint_limits(panda):
    assert panda.within_limits(PANDA_READY)
    q = PANDA_READY.copy()
    q[3] = 0.1  # joint 4 must stay below -0.0698
    assert not panda.within_limits(q)
    with pytest.raises(SafetyStop, match=r"panda_joint4 = 0\.1000 rad .*-0\.0698"):
        panda.check_joint_limits(q)
    q[3] = np.nan
    with pytest.raises(SafetyStop, match="panda_joint4 = nan"):
        panda.check_joint_limits(q)
    with pytest.raises(SafetyStop, match="shape"):
        panda.check_joint_limits([0.0] * 6)


def test_config_limits_may_only_narrow():
    m = load_ur5(dq_max=[1.0] * 6, q_min=[-PI] * 6, q_max=[PI] * 6)
    np.testing.assert_allclose(m.dq_max, 1.0)
    assert not m.within_limits([4.0, 0, 0, 0, 0, 0])
    with pytest.raises(ConfigError, match=r"dq_max\[2\] \(elbow_joint\) = 4\.0"):
        load_ur5(dq_max=[1, 1, 4, 1, 1, 1])
    with pytest.raises(ConfigError, match="dq_max"):
        load_ur5(dq_max=[1, 1, np.nan, 1, 1, 1])


def test_fk_rejects_wrong_length_and_nan(ur5):
    with pytest.raises(PlanningError, match="ur5 q must have 6 values"):
        ur5.fk([0.0] * 5)
    with pytest.raises(PlanningError, match=r"ur5 q\[1\] is nan"):
        ur5.fk([0.0, np.nan, 0, 0, 0, 0])


# -- collision -------------------------------------------------------------------------------
def test_working_poses_are_collision_free(ur5, panda):
    table = [table_box(0.0)]
    assert not ur5.in_collision(UR5_HOME, table)
    assert not panda.in_collision(PANDA_READY, table)
    assert not panda.in_collision(np.zeros(7) + [0, 0, 0, -0.07, 0, 0, 0], table)


def test_adjacent_links_are_pruned(ur5, panda):
    pairs = {frozenset(p) for p in ur5.self_collision_pairs()}
    assert frozenset(("upper_arm_link", "forearm_link")) not in pairs
    assert frozenset(("upper_arm_link", "wrist_1_link")) in pairs
    assert len(pairs) == len(ur5.self_collision_pairs())  # no repeats
    assert frozenset(("panda_link5", "panda_link7")) in {frozenset(p) for p in panda.self_collision_pairs()}


def test_folded_configurations_self_collide(ur5, panda):
    folded = np.array([0.0, -PI / 2, 3.0, 0.0, 0.0, 0.0])  # forearm folded back onto the arm
    assert ur5.in_collision(folded)
    report = ur5.collision_report(folded)
    assert ("upper_arm_link", "wrist_1_link") in report.pairs
    assert "upper_arm_link <-> wrist_1_link" in str(report)
    wrist_in_base = np.array([0.0, 1.7, 0.0, -3.0, 0.0, 0.5, 0.0])
    assert panda.within_limits(wrist_in_base) and panda.in_collision(wrist_in_base)
    assert any("panda_link0" in p for p in panda.collision_report(wrist_in_base).pairs)


def test_collision_with_table_and_objects(ur5):
    low = np.array([0.0, -0.3, 1.2, -1.2, -PI / 2, 0.0])  # wrist dipped below z = 0
    assert not ur5.in_collision(low)
    assert ur5.in_collision(low, [table_box(0.0)])
    assert ("wrist_1_link", "table") in ur5.collision_report(low, [table_box(0.0)]).pairs
    assert not ur5.in_collision(low, [table_box(-0.5)])  # the base stands on the table: ignored
    # A known object just under the tool at home.
    p = ur5.fk(UR5_HOME)[:3, 3]
    cup = Box("cup", [0.04, 0.04, 0.06], make_T(t=p - [0, 0, 0.05]))
    assert ur5.collision_report(UR5_HOME, [table_box(0.0), cup]).pairs == (("wrist_3_link", "cup"),)
    far = Box("cup", [0.04, 0.04, 0.06], make_T(t=p + [0.3, 0, 0]))
    assert not ur5.in_collision(UR5_HOME, [far])


def test_box_in_world_frame_and_tool_boxes():
    T_world_base = make_T(t=[0.5, 0.0, 0.2])  # robot mounted 0.2 m above the world origin
    table_world = table_box(0.0)  # table top at world z = 0, i.e. base z = -0.2
    table_base = table_world.expressed_in(np.linalg.inv(T_world_base))
    np.testing.assert_allclose(table_base.T_ref_box[2, 3], -0.2 - 0.025)
    # Flange 8 cm above the table: free without a gripper, colliding with a 15 cm one.
    ur5 = load_ur5()
    gripper = Box("gripper", [0.04, 0.08, 0.075], make_T(t=[0, 0, 0.075]))
    with_gripper = load_ur5(tool_boxes=[gripper])
    q = with_gripper.ik(make_T(np.diag([1.0, -1.0, -1.0]), [-0.4, -0.2, 0.08]), UR5_HOME).q
    assert not ur5.in_collision(q, [table_box(0.0)])
    assert with_gripper.collision_report(q, [table_box(0.0)]).pairs == (("gripper", "table"),)
    assert ("upper_arm_link", "gripper") in with_gripper.self_collision_pairs()
    assert not load_ur5().in_collision(q, [table_box(0.0)])  # the shared parsed model is untouched


def test_bad_boxes_are_refused(ur5):
    with pytest.raises(PlanningError, match="half_extents"):
        Box("b", [0.1, 0.0, 0.1])
    with pytest.raises(PlanningError, match="T_ref_box"):
        Box("b", [0.1, 0.1, 0.1], np.full((4, 4), np.nan))
    with pytest.raises(TypeError, match="Box"):
        ur5.in_collision(UR5_HOME, [([0.1] * 3, np.eye(4))])
