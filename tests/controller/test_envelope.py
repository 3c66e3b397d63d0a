"""The envelope's checks beyond single points: the arm's body against the table and itself,
linear moves whose tool points leave the box between the end points, the guarded touch's
stale-stream stop, and the Panda's camera body."""

import numpy as np
import pytest

from controller import assembly
from controller.safety import LimitViolation, SafeArm
from controller.safety_limits import panda_safety_limits, ur5_safety_limits
from controller.touch import guarded_touch
from core.errors import DeviceTimeout
from core.transforms import invert, make_T
from planning.kinematics import load_panda, load_ur5, table_box
from sim_fakes.world import PANDA_HOME, UR5_HOME, SimCell
from tests.controller.test_safety import RecordingArm

SEED = 10


def _colliding_targets(model, limits, count: int, rng) -> list[np.ndarray]:
    """Random joint targets whose links hit the table (top at world z = 0) or each other, by the
    project's collision model on the bare arm (no tool boxes)."""
    table = table_box(0.0).expressed_in(invert(limits.T_world_base))
    found = []
    while len(found) < count:
        q = rng.uniform(np.maximum(limits.q_min, -np.pi), np.minimum(limits.q_max, np.pi))
        if model.in_collision(q, [table]):
            found.append(q)
    return found


@pytest.mark.parametrize("robot", ["ur5", "panda"])
def test_joint_targets_whose_links_hit_the_table_or_the_arm_are_refused(robot, sim_config):
    rng = np.random.default_rng(SEED)
    if robot == "ur5":
        model, limits, home = load_ur5(model=sim_config.ur5.model), ur5_safety_limits(sim_config), UR5_HOME
    else:
        model, limits, home = load_panda(), panda_safety_limits(sim_config), PANDA_HOME
    inner = RecordingArm(robot, model, home)
    arm = SafeArm(inner, limits)
    targets = _colliding_targets(model, limits, 120, rng)
    accepted, quantities = [], set()
    for q in targets:
        inner.q = np.array(home, float)
        try:
            arm.move_joints(q)
            accepted.append(q)
        except LimitViolation as e:
            quantities.add(e.quantity.split(".")[-1] if "." in e.quantity else e.quantity)
    assert accepted == [], f"{len(accepted)} of {len(targets)} colliding targets were accepted"
    assert inner.calls == [] and "collision" in quantities


def test_a_collision_names_the_links_and_the_obstacle(sim_config):
    model = load_ur5(model=sim_config.ur5.model)  # the arm the limits are for (a UR5e in the sim)
    limits = ur5_safety_limits(sim_config)
    table = table_box(0.0).expressed_in(invert(limits.T_world_base))
    rng = np.random.default_rng(SEED)
    arm = SafeArm(RecordingArm("ur5", model, UR5_HOME), limits)
    for q in _colliding_targets(model, limits, 40, rng):
        # the target alone, so that the message is about the target's own collision
        try:
            arm.envelope.check_body(q, "probe")
        except LimitViolation as e:
            pairs = e.value
            assert any("table" in b for _, b in pairs) or model.in_collision(q, [table]), pairs
            assert "collision:" in str(e) and "command refused" in str(e)
            return
    pytest.fail("no colliding target was named")


def test_a_linear_move_whose_fingertips_leave_the_box_between_its_end_points_is_refused(sim_config):
    """The flange stays put and turns 150 deg about world y: both end poses keep the fingertips
    6 cm over the table, but half way they point straight down, 2.5 cm into it."""
    cb3 = sim_config.ur5.model_copy(update={"model": "ur5", "rtde_frequency_hz": 125.0})  # the poses are a CB3 UR5's
    limits = ur5_safety_limits(sim_config.model_copy(update={"ur5": cb3}))
    model = load_ur5()
    T_base_world = invert(limits.T_world_base)

    def T_world_tool(down_x: float) -> np.ndarray:
        z = np.array([down_x * np.cos(np.radians(15)), 0.0, -np.sin(np.radians(15))])
        y = np.array([0.0, 1.0, 0.0])
        return make_T(np.column_stack([np.cross(y, z), y, z]), [0.0, -0.1, 0.2])

    start, end = T_base_world @ T_world_tool(-1.0), T_base_world @ T_world_tool(1.0)
    q_start = model.ik(start, q_seed=UR5_HOME)
    assert q_start.success
    inner = RecordingArm("ur5", model, q_start.q)
    arm = SafeArm(inner, limits)
    for T in (start, end):  # the premise: both end points are inside the envelope
        arm.envelope.check_points(arm.envelope.points_at_pose(T), "end point")
    with pytest.raises(LimitViolation) as info:
        arm.move_pose(end, linear=True)
    assert info.value.quantity.startswith("fingertip") and info.value.quantity.endswith(".z_m"), info.value
    assert info.value.value < limits.workspace.min[2] and "on the line" in str(info.value)
    assert inner.calls == []


def test_a_panda_pose_with_its_points_in_the_box_but_its_camera_body_in_the_table_is_refused(sim_config):
    """The flange 7 cm over the table, pointing up: the flange and camera points are inside the box
    (floor 5 cm), but the camera body behind the lens and the wrist links reach into the table."""
    limits = panda_safety_limits(sim_config)
    inner = RecordingArm("panda", load_panda(), PANDA_HOME)
    arm = SafeArm(inner, limits)
    solution = arm.model.ik(invert(limits.T_world_base) @ make_T(np.eye(3), [0.0, 0.3, 0.07]), q_seed=PANDA_HOME,
                            n_seeds=16)
    assert solution.success
    arm.envelope.check_points(arm.envelope.world_points(solution.q), "premise")  # the points alone pass
    with pytest.raises(LimitViolation) as info:
        arm.move_joints(solution.q)  # refused on the way there already: a wrist link meets the table
    assert info.value.quantity == "collision" and "<-> table" in str(info.value), info.value
    with pytest.raises(LimitViolation, match="camera body <-> table"):
        arm.envelope.check_body(solution.q, "the target itself")
    assert inner.calls == []


class FrozenAfter:
    """A tactile sensor whose stream stops updating after ``n`` frames (its newest frame repeats)."""

    def __init__(self, sensor, n: int):
        self.sensor, self.n, self.name, self.calls = sensor, n, sensor.name, 0
        self.frozen = None

    def latest(self, max_age_s=None):
        self.calls += 1
        if self.calls <= self.n:
            self.frozen = self.sensor.latest()
        return self.frozen


def test_a_stale_tactile_stream_stops_the_touch_within_one_servo_period(sim_config):
    cell = SimCell(sim_config)
    with cell:
        ur5, _ = assembly.sim_arms(cell)
        xela = next(s for s in cell.tactile if s.name == "xela")
        xela.start()
        frozen = FrozenAfter(xela, 20)
        events = []  # (what, simulated time ns)
        servo, stop = cell.ur5.servo_joints, cell.ur5.stop
        cell.ur5.servo_joints = lambda q: (events.append(("servo", cell.clock.now_ns())), servo(q))[1]
        cell.ur5.stop = lambda: (events.append(("stop", cell.clock.now_ns())), stop())[1]
        max_age_s = 0.03
        with pytest.raises(DeviceTimeout, match="stale"):
            guarded_touch(ur5, [frozen], ur5.tool_pose().T_base_tool, [0.0, 0.0, -1.0], max_travel_m=0.05,
                          speed_m_s=0.03, tau_f=1.1, max_force_n=15.0, max_sample_age_s=max_age_s)
    stale_from_ns = frozen.frozen.t_ns + int(max_age_s * 1e9)
    first_stop = next(t for what, t in events if what == "stop")
    late_setpoints = [t for what, t in events if what == "servo" and t > stale_from_ns]
    dt_ns = int(ur5.limits.servo_dt_s * 1e9)
    assert first_stop - stale_from_ns <= dt_ns, (first_stop - stale_from_ns) / 1e6
    assert len(late_setpoints) <= 1  # at most the one setpoint of the cycle in which it went stale
    assert all(what == "stop" for what, t in events if t > first_stop)


def test_a_line_may_leave_where_a_press_put_the_fingertips_but_never_go_deeper(sim_config):
    """A touch that presses into the table may end with a fingertip a little below the floor
    limit; the retract from there must be possible, and only a move that goes no further out."""
    from planning.envelope import Envelope

    env = Envelope(ur5_safety_limits(sim_config))
    lo = env.limits.workspace.min
    inside = np.tile([0.2, 0.0, 0.1], (len(env.limits.tool_points), 1))
    pressed = inside.copy()
    pressed[0, 2] = lo[2] - 0.003  # one fingertip 3 mm below the floor limit
    allowance = env.box_excess(pressed)
    env.check_points(pressed, "retract", allowance=allowance)  # staying where it is: allowed
    retract = pressed.copy()
    retract[0, 2] += 0.002
    env.check_points(retract, "retract", allowance=allowance)  # going back up: allowed
    deeper = pressed.copy()
    deeper[0, 2] -= 0.001
    with pytest.raises(LimitViolation, match="outside the workspace"):
        env.check_points(deeper, "retract", allowance=allowance)
    with pytest.raises(LimitViolation):
        env.check_points(pressed, "a move from inside")  # without the allowance the same point is refused
