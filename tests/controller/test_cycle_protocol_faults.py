"""Faults during a cycle through the real client stacks: the fake UR controller killed, a tactile
stream frozen, the camera stopped, the Panda bridge killed. Each time the cell is Held within 1 s
with the reason, nothing recorded is lost, and a resume continues once the device is back (in
sim, the resume restarts a dead child process where the world's arm stands)."""

import json
import signal
import threading
import time

from controller.cycle import run_cycle
from controller.supervisor import Command, State
from tests.controller.protocol_support import short_protocol_cycle
HOLD_WITHIN_S = 1.0


class FaultScript:
    """Listens to the supervisor's events; injects each fault on its trigger and resumes once held."""

    def __init__(self):
        self.sup = self.cell = None
        self.plan = [("explore", self.kill_ur, "fake UR controller"), ("explore", self.freeze_xela, "xela"),
                     ("explore", self.stop_camera, "camera"), ("reconstruct", self.kill_bridge, "panda")]
        self.injected: list[tuple[str, float]] = []  # (what, monotonic s)
        self.holds: list[tuple[str, float]] = []  # (reason, monotonic s)
        self.errors: list[str] = []
        self.pending = False  # a fault injected and not yet held for

    def attach(self, sup, cell):
        self.sup, self.cell = sup, cell
        sup.listeners.append(self.on_event)

    def on_event(self, event):
        if event["kind"] == "phase_enter" and self.plan and event["phase"] == self.plan[0][0] \
                and not self.pending:
            _, inject, expect = self.plan.pop(0)
            self.pending = True
            threading.Thread(target=self._inject, args=(inject, expect), daemon=True).start()
        elif event["kind"] == "state" and event["to"] == "holding":
            self.holds.append((event["reason"], time.monotonic()))
        elif event["kind"] == "state" and event["to"] == "held":
            self.pending = False
            threading.Thread(target=self._resume, daemon=True).start()

    def _inject(self, inject, expect):
        time.sleep(0.5)  # into the phase's first device calls; pacing, not a synchronisation
        t_fault = time.monotonic()
        inject()
        self.injected.append((expect, t_fault))

    def _resume(self):
        if self.cell.sim.camera.unplugged:
            self.cell.sim.camera.unplugged = False  # the technician plugs the camera back in
        xela = self.cell.protocol.fakes["xela"]
        if not xela.streaming:
            xela.streaming = True  # the technician reseats the sensor cable ...
            deadline = time.monotonic() + 5.0
            while not self.cell.health()["xela"].ok and time.monotonic() < deadline:
                time.sleep(0.02)  # ... and resumes once the stream shows again (pacing the poll)
        time.sleep(0.2)  # an operator's pace: a phase still leaving its device call refuses a resume at once
        reply = self.sup.post(Command.RESUME, source="fault test", timeout_s=60.0)
        if not reply.accepted:
            self.errors.append(f"resume refused: {reply.reason}")

    def kill_ur(self):
        self.cell.ur_process.proc.send_signal(signal.SIGKILL)

    def freeze_xela(self):
        self.cell.protocol.fakes["xela"].streaming = False

    def stop_camera(self):
        self.cell.sim.camera.unplugged = True

    def kill_bridge(self):
        self.cell.bridge.kill()


def test_every_fault_holds_within_a_second_and_the_resumed_cycle_completes(tmp_path):
    config, job = short_protocol_cycle(clutter=1)
    config.supervisor.on_hold = "wait"  # the script below resumes, as an operator would
    script = FaultScript()
    outcome = run_cycle(config, job, runs_dir=tmp_path, interactive=False, on_supervisor=script.attach)
    assert not script.errors, script.errors
    assert outcome.state is State.COMPLETE, outcome.reason
    assert [what for what, _ in script.injected] == ["fake UR controller", "xela", "camera", "panda"]
    for expect, t_fault in script.injected:  # the first hold after each fault (load may add others)
        reason, t_hold = next((r, t) for r, t in script.holds if t >= t_fault)
        assert expect in reason, (expect, reason)
        assert t_hold - t_fault < HOLD_WITHIN_S, (expect, t_hold - t_fault)
    events = [json.loads(line) for line in (outcome.run_dir / "events.jsonl").read_text().splitlines()]
    assert [e["seq"] for e in events] == list(range(1, len(events) + 1))
    done = [e["phase"] for e in events if e["kind"] == "phase_done"]
    assert done == ["declutter", "explore", "reconstruct", "estimate"]  # each recorded once: nothing redone
