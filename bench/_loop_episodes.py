"""The work `cell bench loop` puts in each control cycle: repeated guarded touches.

Phases, one ``step()`` per cycle: ``home`` (Ruckig servo stream to the start of the
line), ``approach`` (the driver's guarded move down onto the table, stopped by the
tactile feed's contact), ``retract`` (Ruckig back to the start), ``wait_clear`` (hold
until the feed reports no contact for joints published after the retract).
"""

import math
import time

import numpy as np

from drivers.ur5 import ContactSample, GuardedMove
from sim_fakes.tactile import TactileFeedChannel


class FeedContact:
    """Guarded-move predicate: publish this cycle's joints, answer from the feed's newest sample."""

    def __init__(self, channel: TactileFeedChannel, tau_f: float):
        self.channel, self.tau_f = channel, tau_f
        self.after_ns = 0
        self.published_ns: int | None = None

    def arm(self, after_ns: int) -> None:
        """Only samples of joints published after ``after_ns`` may count."""
        self.after_ns, self.published_ns = after_ns, None

    def __call__(self, state):
        self.channel.write_q(state.q, state.t_ns)
        sample = self.channel.read_sample(tries=2)  # the feed mid-write: ask again next cycle
        if sample is None:
            return False
        s = sample[1]
        t_q, value, published = s[0], s[1], s[2]
        if t_q > self.after_ns and value >= self.tau_f:
            self.published_ns = int(published)
            return ContactSample(int(t_q), s[3:9].copy())
        return False


class TouchEpisodes:
    """Guarded touches back to back, driven by a periodic loop."""

    def __init__(self, stream, model, path: np.ndarray, channel: TactileFeedChannel, *, speed_m_s: float,
                 travel_m: float, accel_m_s2: float, tau_f: float, period_s: float):
        self.stream, self.model, self.path, self.channel = stream, model, path, channel
        self.speed, self.travel, self.accel, self.period_ns = speed_m_s, travel_m, accel_m_s2, int(period_s * 1e9)
        self.predicate = FeedContact(channel, tau_f)
        self.tau_f = tau_f
        self.phase, self.move, self.clear_after_ns = "home", None, 0
        self.touches: list[dict] = []
        stream.set_target(path[0])

    def step(self) -> bool:
        if self.phase == "approach":
            if not self.move.step():
                self._record(self.move.result)
                self.stream.resync()  # the guarded move sent its own commands
                self.stream.set_target(self.path[0])
                self.phase = "retract"
            return True
        state = self.stream.read()
        self.channel.write_q(state.q, state.t_ns)
        if self.phase in ("home", "retract"):
            q, _, _, finished = self.stream.planner.step()
            self.stream.send(q)
            if finished and self.stream.settled(state):
                self.phase, self.clear_after_ns = "wait_clear", time.monotonic_ns()
        else:  # wait_clear
            self.stream.send(self.stream.q_cmd)
            sample = self.channel.read_sample(tries=2)
            if sample is not None and sample[1][0] > self.clear_after_ns and sample[1][1] < self.tau_f:
                self.predicate.arm(time.monotonic_ns())
                self.move = GuardedMove(self.stream, self.model, state, [0.0, 0.0, -1.0], self.predicate,
                                        speed_m_s=self.speed, max_travel_m=self.travel, accel_m_s2=self.accel,
                                        path=self.path)
                self.phase = "approach"
        return True

    def _record(self, result) -> None:
        touch = {"contacted": result.contacted, "travel_m": round(result.travel_m, 6),
                 "loop_stop_cycles": result.stop_cycles}
        if result.contacted and self.predicate.published_ns is not None:
            # cycles from the sample's arrival in shared memory to the cycle that sent the hold
            elapsed = result.t_ns_stop - self.predicate.published_ns
            touch["stop_cycles"] = max(0, math.ceil(elapsed / self.period_ns))
            touch["sample_age_ms"] = round((result.t_ns_stop - result.t_ns_at_contact) / 1e6, 3)
            touch["contact_z_m"] = round(float(result.T_base_tool_at_contact[2, 3]), 6)
        self.touches.append(touch)

    def stop_cycles_max(self) -> int | None:
        cycles = [t["stop_cycles"] for t in self.touches if "stop_cycles" in t]
        return max(cycles) if cycles else None
