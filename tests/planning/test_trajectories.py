"""Ruckig trajectories (offline and online) and Cartesian straight lines."""

import numpy as np
import pytest

from core.errors import PlanningError, SafetyStop
from core.transforms import make_T, rotation_angle
from planning.kinematics import Box, load_ur5, table_box
from planning.trajectories import (
    STREAM_DT,
    UR5_ACCELERATION_MAX,
    MotionLimits,
    OnlineJointPlanner,
    cartesian_line,
    limits_for,
    plan_joint_trajectory,
)

PI = np.pi
UR5_HOME = np.array([0.0, -PI / 2, PI / 2, -PI / 2, -PI / 2, 0.0])
PANDA_READY = np.array([0.0, -PI / 4, 0.0, -3 * PI / 4, 0.0, PI / 2, PI / 4])
# Ruckig meets its limits to ~1e-12; the jerk is checked by finite differences.
TOL = 1e-9


def _assert_within(q, dq, ddq, limits, dt):
    assert np.all(np.abs(dq) <= limits.velocity + TOL)
    assert np.all(np.abs(ddq) <= limits.acceleration + TOL)
    jerk = np.diff(ddq, axis=0) / dt  # mean jerk over each cycle: bounded by the peak
    assert np.all(np.abs(jerk) <= limits.jerk * (1 + 1e-6))
    assert np.all(q >= limits.q_min - TOL) and np.all(q <= limits.q_max + TOL)


# -- offline ---------------------------------------------------------------------------------
@pytest.mark.parametrize("which", ["ur5", "panda"])
def test_trajectory_respects_limits_and_ends_at_target(which, request):
    model = request.getfixturevalue(which)
    limits = limits_for(model)
    rng = np.random.default_rng(5)
    lo, hi = np.maximum(model.q_min, -PI), np.minimum(model.q_max, PI)
    for _ in range(5):
        q0, q1 = rng.uniform(lo, hi), rng.uniform(lo, hi)
        traj = plan_joint_trajectory(q0, q1, limits)
        s = traj.samples(STREAM_DT)
        assert s.t[-1] >= traj.duration and np.allclose(np.diff(s.t), STREAM_DT)
        _assert_within(s.q, s.dq, s.ddq, limits, STREAM_DT)
        np.testing.assert_allclose(s.q[0], q0, atol=1e-12)
        np.testing.assert_allclose(s.q[-1], q1, atol=1e-12)
        np.testing.assert_allclose(s.dq[-1], 0.0, atol=1e-12)
        q, dq, ddq = traj.sample(traj.duration + 1.0)  # clamped: at rest on the target
        np.testing.assert_allclose(q, q1, atol=1e-12)


def test_trajectory_is_time_optimal_for_one_joint(ur5):
    # One joint, rest to rest, long enough to cruise: T = d/v + v/a + a/j.
    limits = limits_for(ur5)
    d = 5.0  # > v (v/a + a/j) = 2.8 rad, so the joint cruises at full speed
    traj = plan_joint_trajectory(np.zeros(6), [d, 0, 0, 0, 0, 0], limits)
    v, a, j = PI, UR5_ACCELERATION_MAX[0], limits.jerk[0]
    assert traj.duration == pytest.approx(d / v + v / a + a / j, rel=1e-9)


def test_trajectory_from_a_moving_start(panda):
    limits = limits_for(panda)
    dq0 = np.array([0.5, -0.3, 0.0, 0.2, 0.0, 0.4, 0.0])
    traj = plan_joint_trajectory(PANDA_READY, PANDA_READY + 0.2, limits, dq0=dq0)
    _, dq, _ = traj.sample(0.0)
    np.testing.assert_allclose(dq, dq0, atol=1e-12)


def test_trajectory_refuses_targets_and_overshoots_outside_limits(panda):
    limits = limits_for(panda)
    q1 = PANDA_READY.copy()
    q1[3] = 0.0
    with pytest.raises(SafetyStop, match="panda_joint4 = 0.0000 rad is outside"):
        plan_joint_trajectory(PANDA_READY, q1, limits)
    # Joint 4 racing towards its upper limit -0.0698: it cannot stop before passing it.
    q0 = PANDA_READY.copy()
    q0[3] = -0.15
    dq0 = np.zeros(7)
    dq0[3] = 2.1  # braking takes ~0.18 rad at 12.5 rad/s^2
    with pytest.raises(SafetyStop, match="panda_joint4 would pass"):
        plan_joint_trajectory(q0, q0, limits, dq0=dq0)
    with pytest.raises(SafetyStop, match="speed"):
        plan_joint_trajectory(q0, q0, limits, dq0=dq0 * 2)


def test_trajectory_rejects_invalid_input(ur5):
    limits = limits_for(ur5)
    with pytest.raises(PlanningError, match=r"q1\[2\] is nan"):
        plan_joint_trajectory(UR5_HOME, [0, 0, np.nan, 0, 0, 0], limits)
    with pytest.raises(PlanningError, match="q0 must have 6 values"):
        plan_joint_trajectory(UR5_HOME[:5], UR5_HOME, limits)
    with pytest.raises(PlanningError, match=r"limits.acceleration\[1\] is 0.0"):
        MotionLimits([1.0] * 6, [1, 0, 1, 1, 1, 1], [1.0] * 6)
    with pytest.raises(PlanningError, match=r"limits.jerk\[0\] is -5.0"):
        MotionLimits([1.0] * 6, [1.0] * 6, [-5, 1, 1, 1, 1, 1])
    with pytest.raises(PlanningError, match="limits.jerk must have 6 values"):
        MotionLimits([1.0] * 6, [1.0] * 6, [1.0] * 5)
    with pytest.raises(PlanningError, match="dt is 0.0"):
        plan_joint_trajectory(UR5_HOME, UR5_HOME + 0.1, limits).samples(0.0)
    with pytest.raises(PlanningError, match="velocity scale"):
        limits.scaled(velocity=1.5)


def test_scaled_limits_slow_the_motion(ur5):
    limits = limits_for(ur5)
    fast = plan_joint_trajectory(UR5_HOME, UR5_HOME + 1.0, limits)
    half = limits.scaled(0.5, 0.5, 0.5)
    slow = plan_joint_trajectory(UR5_HOME, UR5_HOME + 1.0, half)
    assert slow.duration > 1.3 * fast.duration
    s = slow.samples()
    _assert_within(s.q, s.dq, s.ddq, half, s.dt)


# -- online ----------------------------------------------------------------------------------
def test_online_stepping_converges_within_limits(ur5):
    limits = limits_for(ur5)
    planner = OnlineJointPlanner(limits, UR5_HOME)
    target = UR5_HOME + [0.6, -0.4, 0.3, 0.8, -0.2, 1.5]
    planner.set_target(target)
    qs, dqs, ddqs = [], [], []
    q, dq, ddq, finished = planner.step()
    buffers = (q, dq, ddq)
    for _ in range(5000):
        if finished:
            break
        qs.append(q.copy()), dqs.append(dq.copy()), ddqs.append(ddq.copy())
        q, dq, ddq, finished = planner.step()
    assert finished
    assert all(a is b for a, b in zip((q, dq, ddq), buffers))  # no new arrays per step
    np.testing.assert_allclose(q, target, atol=1e-9)
    np.testing.assert_allclose(dq, 0.0, atol=1e-9)
    _assert_within(np.array(qs), np.array(dqs), np.array(ddqs), limits, STREAM_DT)


def test_online_retarget_mid_motion_and_stop(panda):
    limits = limits_for(panda).scaled(0.5, 0.5, 0.5)
    planner = OnlineJointPlanner(limits, PANDA_READY)
    planner.set_target(PANDA_READY + 0.5)
    for _ in range(150):
        planner.step()
    second = PANDA_READY - 0.3
    planner.set_target(second)  # reversal while moving
    dqs = []
    for _ in range(5000):
        q, dq, ddq, finished = planner.step()
        dqs.append(dq.copy())
        if finished:
            break
    assert finished
    np.testing.assert_allclose(q, second, atol=1e-9)
    assert np.all(np.abs(np.array(dqs)) <= limits.velocity + TOL)
    # Stop while moving: it brakes to rest within the limits, wherever that is.
    planner.set_target(PANDA_READY)
    for _ in range(100):
        planner.step()
    planner.stop()
    for n in range(1, 5000):
        q, dq, ddq, finished = planner.step()
        assert np.all(np.abs(ddq) <= limits.acceleration + TOL)
        if finished:
            break
    assert finished and n < 500
    np.testing.assert_allclose(dq, 0.0, atol=1e-9)


def test_online_refuses_targets_outside_limits(panda):
    planner = OnlineJointPlanner(limits_for(panda), PANDA_READY)
    with pytest.raises(SafetyStop, match="panda_joint6"):
        planner.set_target(PANDA_READY + [0, 0, 0, 0, 0, 4.0, 0])
    with pytest.raises(PlanningError, match=r"target q\[0\] is nan"):
        planner.set_target([np.nan] * 7)


# -- Cartesian lines -------------------------------------------------------------------------
def _line_deviation_m(model, path, T0, u, tool=None):
    """Largest distance of the TCP from the line, at waypoints and joint-space midpoints."""
    worst, worst_rot = 0.0, 0.0
    qs = list(path) + [(a + b) / 2 for a, b in zip(path[:-1], path[1:])]
    for q in qs:
        T = model.fk(q) if tool is None else model.fk(q) @ tool
        d = T[:3, 3] - T0[:3, 3]
        worst = max(worst, float(np.linalg.norm(d - (d @ u) * u)))
        worst_rot = max(worst_rot, rotation_angle(T[:3, :3].T @ T0[:3, :3]))
    return worst, worst_rot


@pytest.mark.parametrize("which,q0", [("ur5", UR5_HOME), ("panda", PANDA_READY)])
def test_cartesian_line_stays_straight(which, q0, request):
    model = request.getfixturevalue(which)
    u = np.array([0.0, 0.0, -1.0])  # approach straight down
    T0 = model.fk(q0)
    path = cartesian_line(model, q0, T0, u, 0.12, 0.005)
    assert len(path) == 25 and np.array_equal(path[0], q0)
    end = model.fk(path[-1])
    np.testing.assert_allclose(end[:3, 3], T0[:3, 3] + 0.12 * u, atol=1e-4)
    dev, rot = _line_deviation_m(model, path, T0, u)
    assert dev < 0.5e-3 and rot < 2e-3
    # Retract: the same call back up from the end.
    back = cartesian_line(model, path[-1], None, -u, 0.12, 0.005)
    np.testing.assert_allclose(model.fk(back[-1])[:3, 3], T0[:3, 3], atol=1e-4)


def test_cartesian_line_with_tool_offset_and_slanted_direction(ur5):
    tool = make_T(t=[0.0, 0.0, 0.15])
    T0 = ur5.fk(UR5_HOME) @ tool
    u = np.array([1.0, 1.0, -1.0]) / np.sqrt(3.0)
    path = cartesian_line(ur5, UR5_HOME, T0, u, 0.08, 0.004, tool_offset=tool)
    dev, _ = _line_deviation_m(ur5, path, T0, u, tool)
    assert dev < 0.5e-3


def test_cartesian_line_fails_clearly(ur5):
    # Out through the workspace edge (tool kept pointing down).
    with pytest.raises(PlanningError, match=r"ur5 cartesian line: IK failed at 0\.\d+ of 2\.0000 m"):
        cartesian_line(ur5, UR5_HOME, None, [-1.0, 0.0, 0.0], 2.0, 0.01)
    # Out of the (config-narrowed) joint limits: the pan joint may not turn.
    narrow = load_ur5(q_min=[-0.05] + [-2 * PI] * 5, q_max=[0.05] + [2 * PI] * 5)
    with pytest.raises(PlanningError, match=r"IK failed at 0\.\d+ of 0\.3000 m"):
        cartesian_line(narrow, UR5_HOME, None, [0.0, 1.0, 0.0], 0.3, 0.01)
    with pytest.raises(PlanningError, match="blocked at .* by collision: wrist_3_link <-> table"):
        cartesian_line(ur5, UR5_HOME, None, [0, 0, -1.0], 0.5, 0.01, obstacles=[table_box(0.0)])
    with pytest.raises(PlanningError, match="T_start is 50.00 mm"):
        cartesian_line(ur5, UR5_HOME, ur5.fk(UR5_HOME) @ make_T(t=[0, 0, 0.05]), [0, 0, -1.0], 0.1, 0.01)
    with pytest.raises(PlanningError, match="direction must be a unit vector"):
        cartesian_line(ur5, UR5_HOME, None, [0, 0, -0.1], 0.1, 0.01)
    with pytest.raises(PlanningError, match="step_m is -0.01"):
        cartesian_line(ur5, UR5_HOME, None, [0, 0, -1.0], 0.1, -0.01)
    with pytest.raises(SafetyStop, match="wrist_1_joint"):
        cartesian_line(ur5, UR5_HOME + [0, 0, 0, 9.0, 0, 0], None, [0, 0, -1.0], 0.1, 0.01)


def test_cartesian_line_ignores_objects_not_listed(ur5):
    # The touched object is left out of the obstacles: the tool may reach it.
    p = ur5.fk(UR5_HOME)[:3, 3]
    target = Box("target", [0.03, 0.03, 0.03], make_T(t=p - [0, 0, 0.1]))
    path = cartesian_line(ur5, UR5_HOME, None, [0, 0, -1.0], 0.08, 0.01, obstacles=[table_box(0.0)])
    assert ur5.in_collision(path[-1], [target]) and not ur5.in_collision(path[-1], [table_box(0.0)])
