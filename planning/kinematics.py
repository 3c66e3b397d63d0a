"""Kinematic models of the cell's two arms: FK, Jacobians, IK, joint limits, collision.

The URDFs are the cell's own (``planning/urdf/ur5.urdf``, ``planning/urdf/panda.urdf``),
written from the vendors' published DH / modified-DH parameters with primitive
collision shapes. They are shipped instead of example-robot-data's models, which
would add a ~130 MB download (~400 MB installed) of meshes the cell never draws,
and whose UR5 ``base_link`` is turned by pi about z from the controller's base.

Frames (DESIGN.md names in brackets):
- UR5: ``base`` [ur5_base] is the UR controller's base frame, so ``fk(q)`` is the
  ``tool0`` [ur5_tool0] pose RTDE reports with a zero TCP offset.
- Panda: ``panda_link0`` [panda_base], ``panda_flange`` [panda_flange] 0.107 m after joint 7.
All poses are ``T_base_frame`` 4x4 float64 (m); joint values in rad.

A ``RobotModel`` holds Pinocchio data that its methods overwrite: use one model per
thread. ``load_ur5()`` / ``load_panda()`` parse each URDF once per process and hand
out a fresh ``RobotModel`` (its own data) on every call.
"""

import re
from functools import lru_cache
from pathlib import Path

import numpy as np
import pinocchio as pin

from config.ur_models import UR_MODELS, ur_model
from core.errors import ConfigError, SafetyStop
from planning._checks import as_positive, as_transform, as_vector
from planning.collision import Box, CollisionChecker, CollisionReport, attach_tool_boxes, table_box
from planning.ik import CLIKSolver, IKResult

__all__ = ["Box", "CollisionReport", "IKResult", "RobotModel", "load_panda", "load_ur5",
           "table_box", "URDF_DIR"]

URDF_DIR = Path(__file__).parent / "urdf"
_UR5_DH = UR_MODELS["ur5"].dh  # the values planning/urdf/ur5.urdf is written with

# Slack when testing limits (rad): IK clamps exactly onto a limit, and float round
# trips through a driver must not turn a clamped value into a safety stop.
LIMIT_SLACK_RAD = 1e-9


class RobotModel:
    """One arm: joint names and limits, and the kinematic and collision queries.

    Attributes: ``name``; ``joint_names``; ``n_dof``; ``q_min``, ``q_max`` (rad) and
    ``dq_max`` (rad/s), from the URDF unless narrowed by the caller; ``base_frame``,
    ``tool_frame``.
    """

    def __init__(self, model: pin.Model, geom_model: pin.GeometryModel, *, base_frame: str,
                 tool_frame: str, q_min=None, q_max=None, dq_max=None, tool_boxes=(),
                 disabled_link_pairs: frozenset[frozenset[str]] = frozenset()):
        self.name = model.name
        self._model = model
        self.joint_names = tuple(model.names[1:])
        self.n_dof = model.nq
        self.base_frame, self.tool_frame = base_frame, tool_frame
        self.q_min = _narrowed("q_min", q_min, model.lowerPositionLimit, model, lower=True)
        self.q_max = _narrowed("q_max", q_max, model.upperPositionLimit, model, lower=False)
        self.dq_max = _narrowed("dq_max", dq_max, model.velocityLimit, model, lower=False)
        if np.any(self.q_min >= self.q_max):
            raise ConfigError(f"{self.name}: q_min {self.q_min.tolist()} must be below "
                              f"q_max {self.q_max.tolist()} on every joint")
        if np.any(self.dq_max <= 0.0):
            raise ConfigError(f"{self.name}: dq_max {self.dq_max.tolist()} must be > 0")
        for a in (self.q_min, self.q_max, self.dq_max):
            a.flags.writeable = False
        self._data = model.createData()
        self._tool_id = self._frame_id(tool_frame)
        self._ik = CLIKSolver(model, self._tool_id, self.q_min, self.q_max)
        geom = pin.GeometryModel(geom_model)  # copy: tool boxes and pairs are per instance
        attach_tool_boxes(model, geom, tool_frame, tool_boxes)
        self._collision = CollisionChecker(model, geom, disabled_link_pairs)

    def __repr__(self) -> str:
        return f"RobotModel({self.name!r}, n_dof={self.n_dof}, tool_frame={self.tool_frame!r})"

    # -- kinematics -----------------------------------------------------------------
    def fk(self, q, frame: str | None = None) -> np.ndarray:
        """``T_base_frame`` (4x4, m) at joint values ``q`` (rad); default the tool frame."""
        q = self._q(q)
        fid = self._tool_id if frame is None else self._frame_id(frame)
        pin.forwardKinematics(self._model, self._data, q)
        return pin.updateFramePlacement(self._model, self._data, fid).homogeneous

    def frame_poses(self, q) -> dict[str, np.ndarray]:
        """``T_base_link`` of every link and fixed frame (URDF link names) at ``q``."""
        pin.framesForwardKinematics(self._model, self._data, self._q(q))
        return {f.name: self._data.oMf[i].homogeneous
                for i, f in enumerate(self._model.frames) if f.type == pin.FrameType.BODY}

    def jacobian(self, q, frame: str | None = None) -> np.ndarray:
        """(6, n) Jacobian of ``frame`` (default tool): rows [v; w] in base-frame axes.

        LOCAL_WORLD_ALIGNED: ``v`` is the velocity (m/s) of the frame's origin and ``w``
        its angular velocity (rad/s), both in the base frame.
        """
        fid = self._tool_id if frame is None else self._frame_id(frame)
        return pin.computeFrameJacobian(self._model, self._data, self._q(q), fid,
                                        pin.LOCAL_WORLD_ALIGNED)

    def ik(self, T_base_target, q_seed=None, *, tool_offset=None, n_seeds: int = 8,
           rng: np.random.Generator | int | None = None, pos_tol: float = 1e-4,
           rot_tol: float = 1e-3, max_iter: int = 100) -> IKResult:
        """Joint values putting the TCP at ``T_base_target`` (4x4, m); never raises for reach.

        The TCP is ``T_base_tool @ tool_offset`` (``tool_offset`` = ``T_tool_tcp``, default
        identity). ``q_seed`` (default mid-range) is tried first and kept when it
        converges; otherwise ``n_seeds`` random seeds within limits are tried and the
        converged solution nearest ``q_seed`` wins. ``rng``: a Generator, or an int seed;
        None means seed 0, so the same call always gives the same answer. Tolerances:
        ``pos_tol`` (m), ``rot_tol`` (rad); ``max_iter`` per seed. Unreachable or
        out-of-limits targets give ``success=False`` with the errors of the best try.
        """
        T = pin.SE3(as_transform("T_base_target", T_base_target))
        tool = None if tool_offset is None else pin.SE3(as_transform("tool_offset", tool_offset))
        seed = (self.q_min + self.q_max) / 2.0 if q_seed is None else self._q(q_seed, "q_seed")
        return self._ik.solve(T, seed, tool, max(0, int(n_seeds)), rng,
                              as_positive("pos_tol", pos_tol), as_positive("rot_tol", rot_tol),
                              max(1, int(max_iter)))

    # -- limits -----------------------------------------------------------------------
    def within_limits(self, q) -> bool:
        """True when every joint of ``q`` (rad) is inside [q_min, q_max]."""
        q = self._q(q)
        return bool(np.all(q >= self.q_min - LIMIT_SLACK_RAD) and
                    np.all(q <= self.q_max + LIMIT_SLACK_RAD))

    def check_joint_limits(self, q) -> None:
        """Raise ``SafetyStop`` naming the first joint of ``q`` outside its limits."""
        q = np.asarray(q, dtype=float)
        if q.shape != (self.n_dof,):
            raise SafetyStop(f"{self.name}: joint command has shape {q.shape}, "
                             f"expected ({self.n_dof},); command refused")
        for name, v, lo, hi in zip(self.joint_names, q, self.q_min, self.q_max):
            if not (lo - LIMIT_SLACK_RAD <= v <= hi + LIMIT_SLACK_RAD):  # NaN fails too
                raise SafetyStop(f"{self.name} joint {name} = {v:.4f} rad is outside its limits "
                                 f"[{lo:.4f}, {hi:.4f}] rad; command refused")

    # -- collision --------------------------------------------------------------------
    def in_collision(self, q, obstacles: tuple[Box, ...] | list[Box] = ()) -> bool:
        """True when ``q`` self-collides or touches an obstacle (boxes in the base frame)."""
        return self._collision.colliding(self._q(q), obstacles)

    def collision_report(self, q, obstacles: tuple[Box, ...] | list[Box] = ()) -> CollisionReport:
        """Every colliding pair at ``q``, by link / tool box / obstacle name."""
        return self._collision.report(self._q(q), obstacles)

    def self_collision_pairs(self) -> list[tuple[str, str]]:
        """Link pairs checked for self-collision (adjacent links are pruned)."""
        return self._collision.self_pair_names()

    # -- helpers ----------------------------------------------------------------------
    def _q(self, q, name: str = "q") -> np.ndarray:
        return as_vector(f"{self.name} {name}", q, self.n_dof)

    def _frame_id(self, frame: str) -> int:
        if not self._model.existFrame(frame):
            known = [f.name for f in self._model.frames if f.type == pin.FrameType.BODY]
            raise ConfigError(f"{self.name} has no frame {frame!r}; known: {known}")
        return self._model.getFrameId(frame)


def _narrowed(field: str, value, urdf: np.ndarray, model: pin.Model, *, lower: bool) -> np.ndarray:
    """Caller limits may only narrow the URDF's (the hardware's) limits."""
    urdf = np.array(urdf, dtype=float)
    if value is None:
        return urdf
    try:
        v = as_vector(f"{model.name} {field}", value, model.nq)
    except Exception as e:
        raise ConfigError(str(e)) from e
    wider = v < urdf if lower else v > urdf
    if np.any(wider):
        i = int(np.flatnonzero(wider)[0])
        raise ConfigError(f"{model.name} {field}[{i}] ({model.names[i + 1]}) = {v[i]} is "
                          f"beyond the robot's own limit {urdf[i]}; config limits may only narrow")
    return v


@lru_cache(maxsize=None)
def _parsed(urdf_name: str, arm: str = "") -> tuple[pin.Model, pin.GeometryModel]:
    """Pinocchio model and collision geometry of a shipped URDF, parsed once per process.

    ``arm``: a UR model other than the shipped UR5 (config/ur_models.py); its DH lengths
    replace the UR5's in the URDF text. Treated as read-only: every RobotModel copies
    the geometry model it modifies.
    """
    text = (URDF_DIR / urdf_name).read_text()
    if arm:
        text = _with_dh(text, ur_model(arm).dh)
    model = pin.buildModelFromXML(text)
    return model, pin.buildGeomFromUrdfString(model, text, pin.COLLISION)


def _with_dh(urdf: str, dh: dict[str, float]) -> str:
    """The UR5 URDF with another arm's DH lengths wherever it holds the UR5's (joint origins,
    the shoulder column). The collision cylinders keep the UR5's sizes: close for the UR5e,
    too small for the UR10s (documented in docs/kinematics.md)."""
    for key, value in dh.items():
        pattern = re.compile(r"(?<![\d.])" + re.escape(repr(_UR5_DH[key])) + r"(?!\d)")
        urdf, count = pattern.subn(repr(value), urdf)
        if not count:
            raise ConfigError(f"planning/urdf/ur5.urdf no longer holds the UR5's {key} = {_UR5_DH[key]}")
    return urdf


def load_ur5(*, q_min=None, q_max=None, dq_max=None, tool_boxes=(), model: str = "ur5") -> RobotModel:
    """The UR arm ``model`` (frames ``base`` -> ``tool0``); limits may be narrowed by the config.

    ``model``: ``ur5.model`` (ur5, ur5e, ur10, ur10e). ``tool_boxes``: ``Box`` shapes posed
    in ``tool0`` (gripper, fingers) that then take part in self and obstacle collision checks.
    """
    model, geom = _parsed("ur5.urdf", "" if model == "ur5" else model)
    return RobotModel(model, geom, base_frame="base", tool_frame="tool0", q_min=q_min,
                      q_max=q_max, dq_max=dq_max, tool_boxes=tool_boxes)


def load_panda(*, q_min=None, q_max=None, dq_max=None, tool_boxes=()) -> RobotModel:
    """The Panda (frames ``panda_link0`` -> ``panda_flange``); see ``load_ur5``."""
    model, geom = _parsed("panda.urdf")
    return RobotModel(model, geom, base_frame="panda_link0", tool_frame="panda_flange",
                      q_min=q_min, q_max=q_max, dq_max=dq_max, tool_boxes=tool_boxes)
