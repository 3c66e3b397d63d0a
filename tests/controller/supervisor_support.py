"""Stand-ins for the supervisor's unit tests: devices with scripted health and phases that
record their calls. The engine itself is real; these only stand where the cell's devices
and the phase algorithms go (the end-to-end test runs the real ones)."""

import threading

from drivers.interfaces import Health


class ScriptedDevices:
    def __init__(self):
        self.healthy = {"ur5": True, "panda": True}
        self.calls = {"start": 0, "stop_motion": 0, "safe_home": 0, "recover": 0, "close": 0}
        self.start_error: Exception | None = None

    def start(self):
        self.calls["start"] += 1
        if self.start_error:
            raise self.start_error

    def health(self):
        return {n: Health(ok, "ok" if ok else "stale", "" if ok else "no state for 0.5 s")
                for n, ok in self.healthy.items()}

    def stop_motion(self):
        self.calls["stop_motion"] += 1

    def safe_home(self):
        self.calls["safe_home"] += 1

    def recover(self):
        self.calls["recover"] += 1

    def sim_time_s(self):
        return None

    def close(self):
        self.calls["close"] += 1


class RecordingPhase:
    """A phase that takes ``steps`` actions; ``gate`` (if set) must open before each step."""

    def __init__(self, name, steps=2, *, fail=(), gate: threading.Event | None = None, confirm=None):
        self.name, self.steps, self.fail, self.gate, self.confirm = name, steps, list(fail), gate, confirm
        self.entered = self.exited = self.runs = 0
        self.in_step = threading.Event()

    def enter(self, ctx):
        self.entered += 1

    def run(self, ctx):
        self.runs += 1
        if self.fail:
            raise self.fail.pop(0)
        if self.confirm:
            ctx.confirm(self.confirm)
        for i in range(self.steps):
            ctx.action("touch", step=i)
            self.in_step.set()
            while self.gate is not None and not self.gate.wait(0.01):
                ctx.checkpoint()
        ctx.record.write_json(self.name, "result.json", {"steps": self.steps})
        return {"steps": self.steps}

    def exit(self, ctx):
        self.exited += 1


def wait_for(condition, timeout_s=5.0, what="condition"):
    import time

    deadline = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"{what} not reached within {timeout_s} s")
        time.sleep(0.005)  # pacing the poll
