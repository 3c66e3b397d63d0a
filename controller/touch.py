"""A guarded touch through the Arm interface: advance the tool along a straight
line in servo steps until a tactile sensor reports contact, press a little
further for a contact patch, then retract.

The step per servo period is ``speed * dt``; contact is judged on every period,
so the arm stops within one period of the first sample at or above tau_f.
"""

from dataclasses import dataclass, field

import numpy as np

from core.errors import SafetyStop
from core.transforms import make_T
from controller.safety import SafeArm
from drivers.interfaces import TactileSensor


@dataclass
class TouchResult:
    """What a guarded touch found. Poses are of the tool flange in the arm's base frame."""

    contacted: bool
    travel_m: float
    T_base_tool_at_contact: np.ndarray | None
    frames: dict = field(default_factory=dict)  # sensor name -> TactileFrame at the deepest point
    steps: int = 0


def guarded_touch(arm: SafeArm, sensors: list[TactileSensor], T_base_tool_start: np.ndarray, direction_base: np.ndarray,
                  *, max_travel_m: float, speed_m_s: float, tau_f: float, max_force_n: float,
                  press_m: float = 0.001) -> TouchResult:
    """Move from ``T_base_tool_start`` along ``direction_base`` (unit, arm base frame) until contact.

    The arm's safety limits refuse the touch up front when ``speed_m_s`` or the
    force cap ``max_force_n`` exceed them, and stop it when a taxel force does.
    """
    arm.check_touch(speed_m_s=speed_m_s, max_force_n=max_force_n)
    direction = np.asarray(direction_base, float)
    direction /= np.linalg.norm(direction)
    step = speed_m_s * arm.limits.servo_dt_s
    q = arm.joint_state().q
    travel, contact_at, steps = 0.0, None, 0
    frames = {}
    while travel < max_travel_m:
        travel += step
        steps += 1
        target = make_T(T_base_tool_start[:3, :3], T_base_tool_start[:3, 3] + direction * travel)
        solution = arm.model.ik(target, q_seed=q, n_seeds=1)
        if not solution.success:
            arm.stop()
            raise SafetyStop(f"{arm.name}: the touch line leaves the reachable workspace after {travel * 1000:.1f} mm")
        arm.servo_joints(solution.q)
        q = solution.q
        frames = {s.name: s.latest() for s in sensors}
        arm.check_contact_force(max(float(np.linalg.norm(f.forces, axis=1).max()) for f in frames.values()))
        touching = any(float(f.normalised.max()) >= tau_f for f in frames.values())
        if touching and contact_at is None:
            contact_at = travel
        if contact_at is not None and travel >= contact_at + press_m:
            break
    arm.stop()
    if contact_at is None:
        return TouchResult(False, travel, None, frames, steps)
    return TouchResult(True, travel, arm.tool_pose().T_base_tool, frames, steps)
