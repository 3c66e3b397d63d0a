"""The simulated world follows the real drivers: the arms' joints, as the fake UR controller
and the Panda bridge report them over RTDE and Zenoh, are copied into the ``SimCell``'s arms,
so the simulated fingers, gripper and camera sit where the driven robots are."""

import threading

from sim_fakes.ur5 import mirror_joints

MIRROR_PERIOD_S = 0.004  # faster than the tactile fakes sample (100 Hz) and the UR5 state (125-500 Hz)


class ArmMirror:
    """A thread copying ``source.joint_state().q`` into ``target`` for each (source, target) pair."""

    def __init__(self, pairs, *, period_s: float = MIRROR_PERIOD_S):
        self.pairs, self.period_s = list(pairs), period_s
        self.errors = 0
        self.last_error = ""
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="arm-mirror", daemon=True)

    def start(self) -> "ArmMirror":
        self._thread.start()
        return self

    def stop(self, timeout_s: float = 2.0) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout_s)

    def step(self) -> None:
        for source, target in self.pairs:
            if source.connected:
                mirror_joints(target, source.joint_state().q)

    def _run(self) -> None:
        while not self._stop.wait(self.period_s):
            try:
                self.step()
            except Exception as exc:  # noqa: BLE001 - a stale source is the supervisor's health watch's job
                self.errors += 1
                self.last_error = f"{type(exc).__name__}: {exc}"
