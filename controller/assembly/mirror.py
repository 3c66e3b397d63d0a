"""The simulated world follows the real drivers: the arms' joints, as the fake UR controller
and the Panda bridge report them over RTDE and Zenoh, are copied into the ``SimCell``'s arms,
so the simulated fingers, gripper and camera sit where the driven robots are.

Each copy is ``SimArm.mirror_to``: attached things follow (a held object), the arm's bodies
are checked against the world and pushes happen there, but nothing is refused in this
process. The contact force goes back to the robot that owns the arm (``on_force``: the fake
UR controller's protective stop judges it, as the real controller judges its own force
limit), so one world decides both what the taxels feel and when the arm stops.

Robot time: the copies advance the cell's ``SimClock`` while an arm moves, by the wall time
times ``time_scale`` (the fakes run programmed moves that much faster than real time), or by
the wall time alone while ``paced_in_wall_time()`` says the arm follows a stream the driver
paces itself (a guarded touch: its setpoints leave at the RTDE rate in wall time). The clock
then reads what the real robots would have spent moving, like the in-process cell's.
"""

import threading
import time
from dataclasses import dataclass
from typing import Callable

import numpy as np

MIRROR_PERIOD_S = 0.005  # twice the tactile fakes' 100 Hz: a guarded touch at 10 mm/s moves 0.05 mm per copy
MOVING_RAD = 1e-6  # a joint change above this between two copies is motion


@dataclass
class MirrorLink:
    """``source`` (a connected arm driver) copied into ``target`` (a ``SimArm``)."""

    source: object
    target: object
    on_force: Callable[[np.ndarray], None] | None = None  # the contact force (N, arm base frame)
    paced_in_wall_time: Callable[[], bool] = lambda: False


class ArmMirror:
    """A thread copying each link's joints; ``world_lock`` is held while the world changes."""

    def __init__(self, links: list[MirrorLink], clock, *, world_lock: threading.Lock, time_scale: float = 1.0,
                 period_s: float = MIRROR_PERIOD_S):
        self.links, self.clock, self.world_lock = list(links), clock, world_lock
        self.time_scale, self.period_s = float(time_scale), period_s
        self.errors = 0
        self.last_error = ""
        self.step_s = 0.0  # wall time of the last copy
        self._last_q: dict[int, np.ndarray] = {}
        self._last_t: float | None = None
        self._copying = threading.Lock()  # the thread's copies and sync()'s do not interleave
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="arm-mirror", daemon=True)

    def start(self) -> "ArmMirror":
        self.step()  # the world starts where the robots are
        self._thread.start()
        return self

    def stop(self, timeout_s: float = 2.0) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout_s)

    def step(self) -> None:
        """Copy each moving arm; also from other threads, before the world acts on where an arm
        stands (the jaws close where the driven arm arrived, not where the last periodic copy left it)."""
        with self._copying:
            self._step()

    def _step(self) -> None:
        now = time.monotonic()
        wall_dt = 0.0 if self._last_t is None else now - self._last_t
        self._last_t = now
        factor = None  # robot seconds per wall second of this step; None: nothing moved
        for k, link in enumerate(self.links):
            if not link.source.connected:
                continue
            q = np.asarray(link.source.joint_state().q, float)
            last = self._last_q.get(k)
            moved = last is None or np.abs(q - last).max() > MOVING_RAD
            if moved:  # an arm at rest changes nothing in the world: no contact query (ms each)
                with self.world_lock:
                    link.target.mirror_to(q)
                    force = link.target.contact_force_base()
                if link.on_force is not None:
                    link.on_force(force)
                self._last_q[k] = q
            if moved and last is not None:
                f = 1.0 if link.paced_in_wall_time() else self.time_scale
                factor = f if factor is None else max(factor, f)
        if factor is not None and wall_dt > 0:
            self.clock.advance(wall_dt * factor)

    def _run(self) -> None:
        wait = self.period_s
        while not self._stop.wait(wait):
            t0 = time.monotonic()
            try:
                self.step()
            except Exception as exc:  # noqa: BLE001 - a stale source is the supervisor's health watch's job
                self.errors += 1
                self.last_error = f"{type(exc).__name__}: {exc}"
            # A copy near objects costs ~10 ms of contact queries: rest at least as long as it took, so
            # the drivers' threads in this process (taxel readers, the servo stream) keep the interpreter.
            self.step_s = time.monotonic() - t0
            wait = max(self.period_s, self.step_s)
