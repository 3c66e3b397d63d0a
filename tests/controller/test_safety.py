"""SafeArm: every limit violated raises SafetyStop naming value and limit, and nothing
reaches the wrapped arm; commands within the limits pass through unchanged."""

import numpy as np
import pytest

from controller.safety import LimitViolation, SafeArm
from controller.safety_limits import panda_safety_limits, ur5_safety_limits
from core.errors import SafetyStop
from drivers.interfaces import Arm, JointState, SafetyState, ToolPose
from planning.kinematics import load_panda, load_ur5
from sim_fakes.world import PANDA_HOME, UR5_HOME


class RecordingArm(Arm):
    """Stands at ``q``; records every command it receives."""

    def __init__(self, name, model, q):
        super().__init__(name)
        self.model, self.q, self.n_dof = model, np.array(q, float), model.n_dof
        self.calls: list[tuple] = []

    def _connect(self):
        pass

    def _close(self):
        pass

    def joint_state(self):
        return JointState(0, self.q.copy(), np.zeros(self.n_dof))

    def tool_pose(self):
        return ToolPose(0, self.model.fk(self.q))

    def move_joints(self, q, *, speed_scale=0.5, timeout_s=30.0):
        self.calls.append(("move_joints", np.array(q)))
        return self.joint_state()

    def move_pose(self, T_base_tool, *, linear=False, speed_scale=0.5, timeout_s=30.0):
        self.calls.append(("move_pose", np.array(T_base_tool), linear))
        return self.joint_state()

    def servo_joints(self, q):
        self.calls.append(("servo_joints", np.array(q)))

    def stop(self):
        self.calls.append(("stop",))

    def safety_state(self):
        return SafetyState.NORMAL


@pytest.fixture(params=["panda", "ur5"])
def safe(request, sim_config):
    """A SafeArm around a recording arm at home, for each of the cell's arms."""
    if request.param == "panda":
        model, limits, home = load_panda(), panda_safety_limits(sim_config), PANDA_HOME
    else:
        model, limits, home = load_ur5(), ur5_safety_limits(sim_config), UR5_HOME
    inner = RecordingArm(request.param, model, home)
    arm = SafeArm(inner, limits)
    arm.connect()
    return arm, inner


def refused(inner, call, *, quantity: str, value_text: str, limit_text: str):
    with pytest.raises(LimitViolation) as info:
        call()
    err = info.value
    assert isinstance(err, SafetyStop) and err.quantity.startswith(quantity), err
    assert value_text in str(err) and limit_text in str(err), str(err)
    assert inner.calls == [], f"a refused command reached the arm: {inner.calls}"
    return err


def test_commands_within_the_limits_pass_through(safe):
    arm, inner = safe
    q = inner.q.copy()
    q[0] += 0.05
    arm.move_joints(q, speed_scale=0.5)
    T = inner.tool_pose().T_base_tool.copy()
    T[:3, 3] += [0.0, 0.0, -0.02]
    arm.move_pose(T, linear=True)
    step = inner.q.copy()
    step[0] += 0.001
    arm.servo_joints(step)
    assert [c[0] for c in inner.calls] == ["move_joints", "move_pose", "servo_joints"]
    assert arm.safety_state() is SafetyState.NORMAL and arm.connected


def test_a_joint_outside_its_limits_is_refused(safe):
    arm, inner = safe
    q = inner.q.copy()
    lo, hi = arm.limits.q_min, arm.limits.q_max
    q[2] = hi[2] + 0.1
    err = refused(inner, lambda: arm.move_joints(q), quantity="q[2]", value_text=f"{q[2]:.4f}",
                  limit_text=f"{hi[2]:.4f}")
    assert err.value == pytest.approx(q[2]) and err.limit == (pytest.approx(lo[2]), pytest.approx(hi[2]))
    refused(inner, lambda: arm.servo_joints(q), quantity="q[2]", value_text=f"{q[2]:.4f}", limit_text=f"{hi[2]:.4f}")
    nan = inner.q.copy()
    nan[1] = np.nan
    refused(inner, lambda: arm.move_joints(nan), quantity="q", value_text="nan", limit_text="finite")


def test_a_tool_point_leaving_the_workspace_box_is_refused(safe):
    arm, inner = safe
    T = inner.tool_pose().T_base_tool.copy()
    box_min_z = arm.limits.workspace.min[2]
    # Lower the tool until its lowest checked point is 3 cm under the box floor (world z; bases sit at z=0).
    points = arm._world_points(inner.q)
    T[2, 3] -= points[:, 2].min() - (box_min_z - 0.03)
    assert arm.model.ik(T, q_seed=inner.q).success
    err = refused(inner, lambda: arm.move_pose(T, linear=True), quantity="", value_text="z = ",
                  limit_text=f"min {box_min_z:.4f} m")
    assert err.value < box_min_z and err.limit == pytest.approx(box_min_z)
    q_low = arm.model.ik(T, q_seed=inner.q).q
    refused(inner, lambda: arm.move_joints(q_low), quantity="", value_text="outside the workspace",
            limit_text=f"{box_min_z:.4f}")


def test_speed_scale_beyond_the_limit_is_refused(safe):
    arm, inner = safe
    refused(inner, lambda: arm.move_joints(inner.q, speed_scale=1.5), quantity="speed_scale", value_text="1.5",
            limit_text="1.0")
    refused(inner, lambda: arm.move_pose(inner.tool_pose().T_base_tool, speed_scale=0.0), quantity="speed_scale",
            value_text="0.0", limit_text="1.0")


def test_servo_steps_faster_than_the_joint_or_tool_speed_limit_are_refused(safe):
    arm, inner = safe
    lim = arm.limits
    fast = inner.q.copy()
    fast[0] += 3 * lim.dq_max[0] * lim.servo_dt_s
    refused(inner, lambda: arm.servo_joints(fast), quantity="dq[0]", value_text="rad/s",
            limit_text=f"{lim.dq_max[0]:.4f} rad/s")
    # Just under the joint speed limit, but the base joint swings the tool faster than the cap.
    swing = inner.q.copy()
    swing[0] += 0.99 * lim.dq_max[0] * lim.servo_dt_s
    radius = np.linalg.norm(arm._world_points(inner.q)[:, :2] - lim.T_world_base[:2, 3], axis=1).max()
    assert 0.99 * lim.dq_max[0] * radius > lim.max_tcp_speed_m_s  # the premise of this case
    err = refused(inner, lambda: arm.servo_joints(swing), quantity="tcp_speed_m_s", value_text="m/s",
                  limit_text=f"{lim.max_tcp_speed_m_s:.3f} m/s")
    assert err.value > err.limit


def test_an_unreachable_pose_is_refused(safe):
    arm, inner = safe
    T = np.eye(4)
    T[:3, 3] = [3.0, 0.0, 0.5]
    refused(inner, lambda: arm.move_pose(T), quantity="reach_error_m", value_text="mm", limit_text="0.1 mm")


def test_touch_requests_beyond_the_force_or_speed_cap_are_refused(sim_config):
    model = load_ur5()
    inner = RecordingArm("ur5", model, UR5_HOME)
    arm = SafeArm(inner, ur5_safety_limits(sim_config))
    cap, vmax = sim_config.ur5.max_contact_force_n, sim_config.ur5.max_tcp_speed_m_s
    arm.check_touch(speed_m_s=0.05, max_force_n=cap)  # within limits: no error
    refused(inner, lambda: arm.check_touch(speed_m_s=0.05, max_force_n=cap + 5), quantity="contact_force_n",
            value_text=f"{cap + 5:.2f} N", limit_text=f"{cap:.2f}] N")
    refused(inner, lambda: arm.check_touch(speed_m_s=vmax * 2, max_force_n=5.0), quantity="touch_speed_m_s",
            value_text=f"{vmax * 2:.3f}", limit_text=f"{vmax:.3f}")
    arm.check_contact_force(cap - 1.0)
    assert inner.calls == []


def test_a_measured_contact_force_over_the_cap_stops_the_arm(sim_config):
    model = load_ur5()
    inner = RecordingArm("ur5", model, UR5_HOME)
    arm = SafeArm(inner, ur5_safety_limits(sim_config))
    with pytest.raises(LimitViolation, match=r"17.50 N is over the limit 15.0 N") as info:
        arm.check_contact_force(17.5)
    assert info.value.value == 17.5 and info.value.limit == 15.0
    assert inner.calls == [("stop",)]  # stop is the one thing that must reach the arm


def test_the_viewer_may_not_touch(sim_config):
    model = load_panda()
    inner = RecordingArm("panda", model, PANDA_HOME)
    arm = SafeArm(inner, panda_safety_limits(sim_config))
    refused(inner, lambda: arm.check_touch(speed_m_s=0.01, max_force_n=1.0), quantity="contact_force_n",
            value_text="may not touch", limit_text="no contact force limit")
