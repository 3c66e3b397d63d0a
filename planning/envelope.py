"""The safety envelope of one arm as pure checks: joints, tool points in the workspace box,
the arm's body against the floor and the static obstacles, self-collision, and speeds.

Every check raises ``LimitViolation`` naming the quantity, its value and its limit, or
returns quietly. The supervisor's ``SafeArm`` and the Panda bridge both call these, so
that the two lines of defence cannot drift apart. Limits come from
``config/safety_limits.py``; the body is the shipped URDF's collision shapes plus the
limits' tool boxes (gripper, fingers, camera), checked with ``planning/collision.py``.

Frames: joints in rad; ``T_base_tool`` in the arm's base frame; the workspace box and
tool-point positions in ``world`` (m).
"""

import math

import numpy as np

from config.safety_limits import SafetyLimits
from core.errors import LimitViolation
from core.transforms import invert
from planning.collision import Box
from planning.kinematics import RobotModel, load_panda, load_ur5
from planning.lines import follow_line, line_poses

_SLACK = 1e-9
# Path sampling: at least this fine in joint space (rad) and along a line (m, rad of turn),
# so that a tool point 1 m from the axis moves at most ~2 cm between samples.
JOINT_SAMPLE_RAD = 0.02


def envelope_model(limits: SafetyLimits) -> RobotModel:
    """The arm's kinematic model with the limits' joint range and its tool boxes attached."""
    boxes = [Box(b.name, np.asarray(b.half_extents), b.T_frame_box) for b in limits.tool_boxes]
    kw = dict(q_min=limits.q_min, q_max=limits.q_max, dq_max=limits.dq_max, tool_boxes=boxes)
    # The UR's own DH values (a UR5e is not a UR5): the envelope's IK must be the arm's.
    return load_panda(**kw) if limits.robot == "panda" else load_ur5(model=limits.ur_model, **kw)


class Envelope:
    """The checks of one arm. ``model`` carries the tool boxes (``envelope_model``); one per thread."""

    def __init__(self, limits: SafetyLimits, model: RobotModel | None = None):
        self.limits, self.name = limits, limits.arm
        self.model = model or envelope_model(limits)
        if self.model.n_dof != len(limits.q_min):
            raise ValueError(f"{limits.arm}: model has {self.model.n_dof} joints, limits {len(limits.q_min)}")
        T_base_world = invert(limits.T_world_base)
        self.obstacles = tuple(Box(b.name, np.asarray(b.half_extents), T_base_world @ b.T_frame_box)
                               for b in limits.obstacles)
        self._points = limits.tool_points_array
        self._q_lo, self._q_hi = limits.q_min - _SLACK, limits.q_max + _SLACK
        self._dq_max = limits.dq_max + _SLACK
        self._last_points: tuple[np.ndarray, np.ndarray] | None = None  # (q, its world points): streams reuse it
        self._lo, self._hi = np.asarray(limits.workspace.min, float), np.asarray(limits.workspace.max, float)

    # -- one configuration ---------------------------------------------------------------------
    def check_joints(self, q, what: str) -> np.ndarray:
        n = self.model.n_dof
        q = np.asarray(q, dtype=float)
        if q.shape != (n,) or not np.all(np.isfinite(q)):
            raise LimitViolation(f"{self.name}: {what} must be {n} finite joint angles, got {q.tolist()}",
                                 quantity="q", value=q.tolist(), limit=f"{n} finite values")
        bad = np.flatnonzero((q < self._q_lo) | (q > self._q_hi))
        if bad.size:
            lo, hi = self.limits.q_min, self.limits.q_max
            j = int(bad[0])
            raise LimitViolation(f"{self.name}: {what}: {self.joint(j)} = {q[j]:.4f} rad is outside its limits "
                                 f"[{lo[j]:.4f}, {hi[j]:.4f}] rad; command refused",
                                 quantity=f"q[{j}]", value=float(q[j]), limit=(float(lo[j]), float(hi[j])))
        return q

    def points_at_pose(self, T_base_tool: np.ndarray) -> np.ndarray:
        """World positions (m) of the tool points with the tool at ``T_base_tool``."""
        T = self.limits.T_world_base @ T_base_tool
        return self._points @ T[:3, :3].T + T[:3, 3]

    def world_points(self, q) -> np.ndarray:
        return self.points_at_pose(self.model.fk(q))

    def box_excess(self, points: np.ndarray) -> np.ndarray:
        """Per tool point and axis, how far (m) it lies outside the workspace box (<= 0 inside)."""
        return np.maximum(self._lo - points, points - self._hi)

    def check_points(self, points: np.ndarray, what: str, allowance: np.ndarray | None = None) -> None:
        """Every tool point inside the workspace box, else the first one out, by name and axis.

        ``allowance`` (per point and axis, m): how far outside a point may already be, so that a
        move out of where a contact left the tool is allowed as long as it goes no further out.
        """
        outside = self.box_excess(points)
        if allowance is not None:
            outside = outside - np.maximum(allowance, 0.0) - _SLACK
        if outside.max() <= 0.0:
            return
        i, axis = np.unravel_index(int(np.argmax(outside)), outside.shape)
        name, p, box = self.limits.tool_points[i][0], points[i], self.limits.workspace
        side, bound = ("min", self._lo[axis]) if p[axis] < self._lo[axis] else ("max", self._hi[axis])
        raise LimitViolation(
            f"{self.name}: {what} takes the {name} to world {np.round(p, 4).tolist()} m, outside the workspace: "
            f"{'xyz'[axis]} = {p[axis]:.4f} m beyond {side} {bound:.4f} m (box min {list(box.min)}, max "
            f"{list(box.max)}); command refused",
            quantity=f"{name}.{'xyz'[axis]}_m", value=float(p[axis]), limit=float(bound))

    def contacts(self, q) -> frozenset:
        """The (body, body) pairs in contact at ``q`` (empty when clear)."""
        if not self.model.in_collision(q, self.obstacles):
            return frozenset()
        return frozenset(tuple(p) for p in self.model.collision_report(q, self.obstacles).pairs)

    def check_body(self, q, what: str, already: frozenset = frozenset()) -> None:
        """No link, tool box or camera body touches the floor, an obstacle or another link.

        ``already``: the pairs in contact where the move starts (a press can leave the finger box
        grazing the table); they may persist while the arm moves out, no new pair may appear.
        """
        if not self.model.in_collision(q, self.obstacles):
            return
        report = self.model.collision_report(q, self.obstacles)
        if already and {tuple(p) for p in report.pairs} <= already:
            return
        raise LimitViolation(f"{self.name}: {what} at joints {np.round(q, 4).tolist()} puts the arm in {report}; "
                             "command refused", quantity="collision", value=[list(p) for p in report.pairs],
                             limit="no contact with the floor, the static obstacles or the arm itself")

    def check_configuration(self, q, what: str, allowance: np.ndarray | None = None,
                            already: frozenset = frozenset()) -> np.ndarray:
        q = self.check_joints(q, what)
        self.check_points(self.world_points(q), what, allowance)
        self.check_body(q, what, already)
        return q

    # -- paths ---------------------------------------------------------------------------------
    def joint_path(self, q0, q1) -> list[np.ndarray]:
        """Samples of the joint-space straight line from ``q0`` to ``q1``, both ends included."""
        q0, q1 = np.asarray(q0, float), np.asarray(q1, float)
        n = max(self.limits.path_samples, math.ceil(float(np.max(np.abs(q1 - q0))) / JOINT_SAMPLE_RAD))
        return [q0 + s * (q1 - q0) for s in np.linspace(0.0, 1.0, n + 1)]

    def check_joint_path(self, path, what: str) -> None:
        """Every configuration after the first (where the arm already is)."""
        already = self.contacts(path[0])
        for q in path[1:]:
            self.check_configuration(q, what, already=already)

    def check_line(self, q0, T1: np.ndarray, what: str) -> list[np.ndarray]:
        """A linear move from joints ``q0`` to tool pose ``T1``: position interpolated, orientation
        slerped. Tool points are checked at every sample first (no IK needed: they are rigid with the
        tool), then the body along joints that follow the line by IK; those joints are returned."""
        poses = self.line_poses(self.model.fk(q0), T1)
        already = self.box_excess(self.points_at_pose(poses[0]))  # a pressing touch may end a little outside
        touching = self.contacts(q0)
        for k, T in enumerate(poses[1:], 1):
            self.check_points(self.points_at_pose(T), f"{what} (sample {k} of {len(poses) - 1} on the line)",
                              allowance=already)
        path = [np.asarray(q0, float)]
        for k, r in follow_line(self.model, q0, poses):  # stays on the branch the arm is on
            if not r.success:
                raise LimitViolation(f"{self.name}: {what}: the line cannot be followed at sample {k} of "
                                     f"{len(poses) - 1} (IK residual {r.pos_err_m * 1e3:.2f} mm); command refused",
                                     quantity="line_reach_error_m", value=r.pos_err_m, limit=1e-4)
            path.append(self.check_configuration(r.q, f"{what} (sample {k} on the line)", already, touching))
        return path

    def line_poses(self, T0: np.ndarray, T1: np.ndarray) -> list[np.ndarray]:
        return line_poses(T0, T1, min_samples=self.limits.path_samples)

    # -- streamed steps ------------------------------------------------------------------------
    def check_step(self, q_prev, q, dt_s: float, what: str, points: np.ndarray | None = None) -> None:
        """One setpoint after ``q_prev``, ``dt_s`` later: joint speeds and tool-point speeds
        (``points``: the world points at ``q`` when already known)."""
        lim = self.limits
        speed = np.abs(q - q_prev) / dt_s
        bad = np.flatnonzero(speed > self._dq_max)
        if bad.size:
            j = int(bad[0])
            raise LimitViolation(f"{self.name}: {what} on {self.joint(j)} moves at {speed[j]:.4f} rad/s, over "
                                 f"its speed limit {lim.dq_max[j]:.4f} rad/s; command refused",
                                 quantity=f"dq[{j}]", value=float(speed[j]), limit=float(lim.dq_max[j]))
        here = self.world_points(q) if points is None else points
        v = np.linalg.norm(here - self._points_at(q_prev), axis=1) / dt_s
        i = int(np.argmax(v))
        if v[i] > lim.max_tcp_speed_m_s + _SLACK:
            raise LimitViolation(f"{self.name}: {what} moves {lim.tool_points[i][0]} at {v[i]:.3f} m/s, over the "
                                 f"tool speed limit {lim.max_tcp_speed_m_s:.3f} m/s; command refused",
                                 quantity="tcp_speed_m_s", value=float(v[i]), limit=lim.max_tcp_speed_m_s)

    def check_setpoint(self, q_prev, q, dt_s: float, what: str = "servo setpoint") -> np.ndarray:
        """Everything a streamed setpoint must satisfy: joints, speeds, tool points, body."""
        q = self.check_joints(q, what)
        points = self.world_points(q)
        self.check_step(q_prev, q, dt_s, what, points)
        self.check_points(points, what)
        self.check_body(q, what)
        self._last_points = (q, points)
        return q

    def _points_at(self, q) -> np.ndarray:
        """World points at ``q``, reusing the last setpoint's (a stream's previous one)."""
        last = self._last_points
        if last is not None and np.array_equal(last[0], q):
            return last[1]
        return self.world_points(q)

    def joint(self, j: int) -> str:
        names = self.model.joint_names
        return names[j] if j < len(names) else f"joint {j}"


