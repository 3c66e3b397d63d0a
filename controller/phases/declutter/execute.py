"""Execute one planned declutter action through the device interfaces.

Moves go to the UR5 through ``SafeArm`` (joint-space moves to checked IK
solutions, linear moves for descents, sweeps and lifts); the gripper opens and
closes. A grasp counts as held only when the jaws stop on something while closing
(``CONTACT_CLOSING``); otherwise the jaws open again and the arm withdraws, and
the next top view decides what to do. Jaws that stop wider than the object's seen
width (plus ``JAW_WIDTH_TOLERANCE_M``) squeeze something else: they open at once and
the arm withdraws straight up. Descents and sweeps (``Step.guarded``) run as guarded
moves on the arm's force reading (``safe_motion.guarded_line``): a finger meeting what the
view did not show ends the step there (``blocked``), the arm withdraws and the next
top view decides, where the controller's protective stop would have held the cell.
Nothing here moves an object itself.
"""

import time
from dataclasses import dataclass, field

import numpy as np

from controller.phases.declutter.devices import DeclutterDevices
from controller.safe_motion import guarded_line
from core.transforms import invert
from drivers.interfaces import ObjectDetection
from planning.declutter_actions import ActionPlan

GRIPPER_SPEED_M_S = 0.1
GRIPPER_FORCE_N = 60.0
# A full close takes 1.4 s on the 2F-140 (140 mm at 0.1 m/s); the simulated jaws settle in the
# supervisor's own process and take longer on a loaded host: the bound stops a stuck gripper only.
GRIPPER_TIMEOUT_S = 10.0
MOVE_SPEED_SCALE = 0.5
LINEAR_SPEED_SCALE = 0.2
MOVE_TIMEOUT_S = 30.0
WITHDRAW_M = 0.12
JAW_WIDTH_TOLERANCE_M = 0.015  # jaws stopping this much wider than the object's seen width met something else


@dataclass
class ActionRecord:
    """What one action did: its plan, whether the jaws held something, the steps run, time (s)."""

    index: int
    kind: str
    name: str
    held: bool | None
    steps_done: list[str] = field(default_factory=list)
    wall_s: float = 0.0
    note: str = ""
    detail: dict = field(default_factory=dict)
    target_shift_m: float | None = None  # the target's displacement seen in the next top view (m)
    blocked: bool = False  # the force guard ended a guarded step: something unseen was in the way

    def to_json(self) -> dict:
        return {"index": self.index, "kind": self.kind, "object": self.name, "held": self.held,
                "blocked": self.blocked,
                "steps": self.steps_done, "wall_s": round(self.wall_s, 3), "note": self.note, "plan": self.detail,
                "target_shift_m": None if self.target_shift_m is None or not np.isfinite(self.target_shift_m)
                else round(self.target_shift_m, 4)}


def _tool0(devices: DeclutterDevices, T_world_gripper: np.ndarray) -> np.ndarray:
    return invert(devices.T_world_ur5_base) @ T_world_gripper @ invert(devices.T_tool0_gripper)


def _move(devices: DeclutterDevices, T_world_gripper: np.ndarray, linear: bool) -> None:
    devices.ur5.move_pose(_tool0(devices, T_world_gripper), linear=linear,
                          speed_scale=LINEAR_SPEED_SCALE if linear else MOVE_SPEED_SCALE, timeout_s=MOVE_TIMEOUT_S)


def _guarded_line(devices: DeclutterDevices, T_world_to: np.ndarray) -> str:
    """A straight move to ``T_world_to`` guarded on the arm's force reading (``safe_motion.guarded_line``);
    '' when it arrived, else why it stopped."""
    arm = devices.ur5
    speed = LINEAR_SPEED_SCALE * arm.limits.max_tcp_speed_m_s
    stopped_at = guarded_line(arm, _tool0(devices, T_world_to), speed_m_s=speed, timeout_s=MOVE_TIMEOUT_S)
    if stopped_at is None:
        return ""
    return (f"the force guard stopped it after {stopped_at * 1000:.0f} mm: something the view did not show is "
            "in the way")


def execute(plan: ActionPlan, devices: DeclutterDevices, index: int) -> ActionRecord:
    """Run ``plan``'s steps; device errors and safety stops propagate to the caller (which holds the cell)."""
    t0 = time.monotonic()
    record = ActionRecord(index, plan.kind, plan.name, None if plan.kind == "push" else False, detail=plan.detail)
    for step in plan.steps:
        if step.kind == "gripper":
            force = GRIPPER_FORCE_N if step.force_n is None else step.force_n
            status = devices.gripper.move(step.width_m, GRIPPER_SPEED_M_S, force, timeout_s=GRIPPER_TIMEOUT_S)
            if plan.kind == "grasp" and step.label == "close":
                record.held = status.object_detection == ObjectDetection.CONTACT_CLOSING
                expected = plan.detail.get("width_m", np.inf) + JAW_WIDTH_TOLERANCE_M
                if not record.held:
                    record.note = f"the jaws closed to {status.width_m * 1000:.1f} mm without stopping on the object"
                elif status.width_m > expected:  # squeezing something wider: the target or a neighbour, not it
                    record.held = False
                    record.note = (f"the jaws stopped at {status.width_m * 1000:.1f} mm, wider than the object's "
                                   f"{plan.detail['width_m'] * 1000:.1f} mm: something else is between them; released")
                if not record.held:
                    devices.gripper.move(plan.steps[0].width_m, GRIPPER_SPEED_M_S, GRIPPER_FORCE_N,
                                         timeout_s=GRIPPER_TIMEOUT_S)
                    _withdraw(devices)
                    record.steps_done.append("withdraw")
                    break
        elif step.guarded and step.linear:
            why = _guarded_line(devices, step.T_world_gripper)
            if why:
                record.blocked, record.note = True, f"{step.label}: {why}; withdrawn"
                _withdraw(devices)
                record.steps_done.append("withdraw")
                break
        else:
            _move(devices, step.T_world_gripper, step.linear)
        record.steps_done.append(step.label)
    record.wall_s = time.monotonic() - t0
    return record


def _withdraw(devices: DeclutterDevices) -> None:
    """Straight up WITHDRAW_M from where the arm stopped (its FK: the pose it stands at)."""
    arm = devices.ur5
    T = arm.model.fk(arm.joint_state().q)
    T[:3, 3] += invert(devices.T_world_ur5_base)[:3, :3] @ np.array([0.0, 0.0, WITHDRAW_M])
    arm.move_pose(T, linear=True, speed_scale=LINEAR_SPEED_SCALE, timeout_s=MOVE_TIMEOUT_S)
