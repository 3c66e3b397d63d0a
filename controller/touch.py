"""A guarded touch through the envelope: advance the tool along a straight line until a
tactile sensor reports contact, press a little further for a contact patch, stop.

It runs as ``SafeArm.guarded_move``: the whole line is checked up front (workspace, body,
travel, speed, force cap), the taxel forces are checked against the cap every cycle, and
a tactile stream that goes stale (its newest frame older than ``max_sample_age_s`` by the
arm's own clock) stops the arm in that cycle, before another setpoint leaves, instead of
leaving it to the controller's watchdog.
"""

from dataclasses import dataclass, field

import numpy as np

from controller.safety import SafeArm
from core.errors import DeviceTimeout, SafetyStop
from drivers.interfaces import TactileSensor

AT_START_M = 1e-3  # the arm must stand this close to the touch's start pose


@dataclass
class TouchResult:
    """What a guarded touch found. Poses are of the tool flange in the arm's base frame."""

    contacted: bool
    travel_m: float
    T_base_tool_at_contact: np.ndarray | None
    frames: dict = field(default_factory=dict)  # sensor name -> TactileFrame at the deepest point
    steps: int = 0
    # The frames and flange pose (base frame) at the touch's highest normalised reading: a light
    # object that slides or tips away carries less force at the deepest point than at first contact.
    peak_frames: dict = field(default_factory=dict)
    T_base_tool_at_peak: np.ndarray | None = None
    # Stopped by the arm's force guard with no taxel at tau_f: something pressed a bare part of the
    # finger or the arm (where, the taxels cannot say); the travel before it was still felt free.
    blocked: bool = False


class TactilePredicate:
    """Per cycle: the newest frame of every sensor (fresh, or DeviceTimeout), contact and press depth."""

    def __init__(self, arm: SafeArm, sensors: list[TactileSensor], T_start: np.ndarray, direction: np.ndarray,
                 *, tau_f: float, press_m: float, max_sample_age_s: float):
        self.arm, self.sensors, self.tau_f, self.press_m = arm, sensors, tau_f, press_m
        self.start, self.direction, self.max_age_ns = T_start[:3, 3], direction, int(max_sample_age_s * 1e9)
        self.frames: dict = {}
        self.contact_at: float | None = None
        self.peak, self.peak_frames, self.peak_q = -np.inf, {}, None

    def __call__(self, state) -> bool:
        frames = {}
        for s in self.sensors:
            f = s.latest(max_age_s=self.max_age_ns / 1e9)
            age_ns = state.t_ns - f.t_ns  # the arm's clock: monotonic, or the simulated clock
            if age_ns > self.max_age_ns:
                raise DeviceTimeout(f"{s.name}: tactile stream stale during a guarded touch (newest frame "
                                    f"{age_ns / 1e6:.1f} ms old, limit {self.max_age_ns / 1e6:.1f} ms); arm stopped")
            frames[s.name] = f
        self.frames = frames
        highest = max((float(f.normalised.max()) for f in frames.values()), default=-np.inf)
        if highest > self.peak:
            self.peak, self.peak_frames, self.peak_q = highest, frames, np.array(state.q, float)
        travel = float(np.dot(self.arm.model.fk(state.q)[:3, 3] - self.start, self.direction))
        if self.contact_at is None and any(float(f.normalised.max()) >= self.tau_f for f in frames.values()):
            self.contact_at = travel
        return self.contact_at is not None and travel >= self.contact_at + self.press_m

    def force_n(self) -> float:
        return max((float(np.linalg.norm(f.forces, axis=1).max()) for f in self.frames.values()), default=0.0)


def guarded_touch(arm: SafeArm, sensors: list[TactileSensor], T_base_tool_start: np.ndarray, direction_base: np.ndarray,
                  *, max_travel_m: float, speed_m_s: float, tau_f: float, max_force_n: float,
                  max_sample_age_s: float, press_m: float = 0.001, pace=None) -> TouchResult:
    """Move from ``T_base_tool_start`` (where the arm stands) along ``direction_base`` (arm base frame).

    ``max_sample_age_s``: a frame older than this stops the touch (``stale_after_s`` gives the usual value).
    """
    # The arm's FK of its joints, as the travel below is measured: the reported tool pose carries the
    # arm's kinematic error (0.3 mm in the sim), and two readings of it differ by more than AT_START_M.
    T_now = arm.model.fk(arm.joint_state().q)
    off = float(np.linalg.norm(T_now[:3, 3] - np.asarray(T_base_tool_start)[:3, 3]))
    if off > AT_START_M:
        raise SafetyStop(f"{arm.name}: a guarded touch starts where the arm stands, but it is {off * 1e3:.1f} mm "
                         "from the touch's start pose; move there first")
    direction = np.asarray(direction_base, float)
    direction = direction / np.linalg.norm(direction)
    predicate = TactilePredicate(arm, sensors, T_now, direction, tau_f=tau_f, press_m=press_m,
                                 max_sample_age_s=max_sample_age_s)
    result = arm.guarded_move(direction, predicate, speed_m_s=speed_m_s, max_travel_m=max_travel_m,
                              max_force_n=max_force_n, contact_force=predicate.force_n, pace=pace)
    T_peak = None if predicate.peak_q is None else arm.model.fk(predicate.peak_q)
    if predicate.contact_at is None:
        return TouchResult(False, result.travel_m, None, predicate.frames, result.cycles, predicate.peak_frames, T_peak,
                           blocked=result.reason == "force")
    return TouchResult(True, result.travel_m, arm.tool_pose().T_base_tool, predicate.frames, result.cycles,
                       predicate.peak_frames, T_peak)


def stale_after_s(sensor_configs) -> float:
    """The longest ``stale_periods`` x period of the configured tactile sensors (s)."""
    return max(s.stale_periods / s.rate_hz for s in sensor_configs)
