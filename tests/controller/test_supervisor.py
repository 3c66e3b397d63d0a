"""The supervisor's engine: the transition table for every command in every state, phases
entered and left exactly once, hold / resume / stop / abort, faults and timeouts that hold
with the reason, bounded retries, operator confirmation, and resume from a run record."""

import threading
import time

import pytest

from controller.supervisor import (TRANSITIONS, Command, Internal, PhasePolicy, RunRecord, State, Supervisor,
                                   next_state, refusal)
from core.errors import DeviceTimeout, SafetyStop
from tests.controller.supervisor_support import RecordingPhase, ScriptedDevices, wait_for

PHASES = ("declutter", "explore", "reconstruct", "estimate", "calibrate")


@pytest.fixture
def record(tmp_path):
    rec = RunRecord.create(tmp_path, config_yaml="name: test\n", label="t")
    yield rec
    rec.close()


def _supervisor(record, phases, devices=None, **kwargs):
    sup = Supervisor(phases, devices or ScriptedDevices(), record, watch_period_s=0.01, **kwargs)
    return sup


def _in_thread(sup, **kwargs):
    result = {}
    thread = threading.Thread(target=lambda: result.update(state=sup.run(timeout_s=20, **kwargs)), daemon=True)
    thread.start()
    return thread, result


# -- the table -------------------------------------------------------------------------------
@pytest.mark.parametrize("state", list(State))
@pytest.mark.parametrize("command", [c for c in Command if c is not Command.CONFIRM])
def test_every_command_in_every_state_is_either_a_transition_or_refused_with_a_reason(state, command):
    target = next_state(state, command)
    if target is None:
        reason = refusal(state, command)
        assert state.value in reason and ("wait" in reason or "`" in reason)
    else:
        assert (state, command) in TRANSITIONS


def test_the_table_follows_packml_where_it_matters():
    assert next_state(State.IDLE, Command.START) is State.STARTING
    assert next_state(State.EXECUTE, Command.HOLD) is State.HOLDING
    assert next_state(State.HELD, Command.RESUME) is State.UNHOLDING
    assert next_state(State.EXECUTE, Internal.FAULT) is State.HOLDING  # a fault holds; never aborts
    assert next_state(State.HELD, Internal.FAULT) is None
    assert all(next_state(s, Command.ABORT) is State.ABORTING for s in State if s not in
               (State.ABORTING, State.ABORTED))
    assert next_state(State.ABORTED, Command.RESET) is None  # clear first
    for acting in (State.STARTING, State.HOLDING, State.STOPPING, State.ABORTING, State.CLEARING,
                   State.RESETTING, State.COMPLETING, State.UNHOLDING):
        assert next_state(acting, Internal.SC) is not None


def test_refused_command_is_answered_and_changes_nothing(record):
    sup = _supervisor(record, [RecordingPhase(p) for p in PHASES])
    thread, _ = _in_thread(sup, hold_exits=True)
    reply = sup.post(Command.RESUME)
    assert not reply.accepted and "idle" in reply.reason and sup.state is State.IDLE
    assert not sup.post(Command.CONFIRM).accepted
    sup.post(Command.ABORT)
    thread.join(5)
    kinds = [e["kind"] for e in record.events()]
    assert "refused" in kinds and sup.state is State.ABORTED


# -- a cycle ---------------------------------------------------------------------------------
def test_a_cycle_runs_every_phase_once_in_order_and_records_it(record):
    phases = [RecordingPhase(p) for p in PHASES]
    devices = ScriptedDevices()
    sup = _supervisor(record, phases, devices)
    thread, result = _in_thread(sup)
    assert sup.post(Command.START).accepted
    thread.join(10)
    assert result["state"] is State.COMPLETE
    assert [(p.entered, p.exited, p.runs) for p in phases] == [(1, 1, 1)] * 5
    events = record.events()
    assert [e["seq"] for e in events] == list(range(1, len(events) + 1))  # gap-free
    done = [e["phase"] for e in events if e["kind"] == "phase_done"]
    assert done == list(PHASES)
    assert record.completed(PHASES) == list(PHASES)
    assert record.summary_of("explore")["actions"] == {"touch": 2}
    assert devices.calls["start"] == 1


def test_hold_stops_the_robots_and_resume_reruns_the_interrupted_phase(record):
    gate = threading.Event()
    explore = RecordingPhase("explore", steps=3, gate=gate)
    phases = [RecordingPhase("declutter"), explore, RecordingPhase("estimate")]
    devices = ScriptedDevices()
    sup = _supervisor(record, phases, devices)
    thread, result = _in_thread(sup)
    sup.post(Command.START)
    assert explore.in_step.wait(5)
    assert sup.post(Command.HOLD).accepted
    wait_for(lambda: sup.state is State.HELD, what="Held")
    assert devices.calls["stop_motion"] == 1 and explore.entered == explore.exited == 1
    assert record.completed([p.name for p in phases]) == ["declutter"]
    gate.set()
    assert sup.post(Command.RESUME).accepted
    thread.join(10)
    assert result["state"] is State.COMPLETE
    assert explore.entered == explore.exited == 2 and phases[0].runs == 1


def test_abort_stops_at_once_cleans_up_and_goes_home(record):
    gate = threading.Event()
    explore = RecordingPhase("explore", gate=gate)
    devices = ScriptedDevices()
    sup = _supervisor(record, [explore, RecordingPhase("estimate")], devices)
    thread, result = _in_thread(sup)
    sup.post(Command.START)
    assert explore.in_step.wait(5)
    sup.post(Command.ABORT, source="test")
    thread.join(10)
    assert result["state"] is State.ABORTED and "abort by test" in sup.reason
    assert devices.calls["stop_motion"] == 1 and devices.calls["safe_home"] == 1
    assert explore.entered == explore.exited == 1


def test_a_stale_device_holds_the_cell_with_the_reason_within_a_second(record):
    gate = threading.Event()
    explore = RecordingPhase("explore", gate=gate)
    devices = ScriptedDevices()
    sup = _supervisor(record, [explore], devices)
    thread, _ = _in_thread(sup, hold_exits=True)
    sup.post(Command.START)
    assert explore.in_step.wait(5)
    t0 = time.monotonic()
    devices.healthy["panda"] = False
    thread.join(5)
    assert sup.state is State.HELD and time.monotonic() - t0 < 1.0
    assert "panda stale" in sup.reason and devices.calls["stop_motion"] == 1


def test_resume_is_refused_back_to_held_until_the_device_is_back(record):
    gate = threading.Event()
    explore = RecordingPhase("explore", gate=gate)
    devices = ScriptedDevices()
    sup = _supervisor(record, [explore], devices)
    thread, result = _in_thread(sup)
    sup.post(Command.START)
    assert explore.in_step.wait(5)
    devices.healthy["ur5"] = False
    wait_for(lambda: sup.state is State.HELD)
    sup.post(Command.RESUME)
    wait_for(lambda: sup.state is State.HELD and "not ready" in sup.reason, what="held again, not ready")
    devices.healthy["ur5"] = True
    gate.set()
    sup.post(Command.RESUME)
    thread.join(10)
    assert result["state"] is State.COMPLETE


def test_a_phase_past_its_timeout_holds(record):
    explore = RecordingPhase("explore", gate=threading.Event())
    sup = _supervisor(record, [explore], policies={"explore": PhasePolicy(timeout_s=0.2, retries=0)})
    thread, _ = _in_thread(sup, hold_exits=True)
    sup.post(Command.START)
    thread.join(5)
    assert sup.state is State.HELD and "ran past its timeout" in sup.reason
    assert explore.entered == explore.exited == 1


def test_retryable_failures_are_retried_a_bounded_number_of_times(record):
    flaky = RecordingPhase("explore", fail=[DeviceTimeout("camera: no frame within 2 s")])
    sup = _supervisor(record, [flaky], policies={"explore": PhasePolicy(retries=1)})
    thread, result = _in_thread(sup)
    sup.post(Command.START)
    thread.join(5)
    assert result["state"] is State.COMPLETE and record.summary_of("explore")["attempts"] == 2
    assert flaky.entered == flaky.exited == 2


def test_failures_beyond_the_retries_and_safety_stops_hold_without_retry(tmp_path):
    for error, runs in ((DeviceTimeout("x"), 2), (SafetyStop("ur5: tool z -0.01 m below the floor"), 1)):
        record = RunRecord.create(tmp_path, config_yaml="")
        phase = RecordingPhase("explore", fail=[error] * 3)
        sup = _supervisor(record, [phase], policies={"explore": PhasePolicy(retries=1)})
        thread, _ = _in_thread(sup, hold_exits=True)
        sup.post(Command.START)
        thread.join(5)
        assert sup.state is State.HELD and str(error) in sup.reason
        assert phase.runs == runs == phase.exited
        record.close()


def test_operator_confirmation_gates_the_phase(record):
    touch = RecordingPhase("explore", confirm="first touch on the target: is the cell clear?")
    sup = _supervisor(record, [touch])
    thread, result = _in_thread(sup)
    sup.post(Command.START)
    wait_for(lambda: sup.gate.pending, what="a pending confirmation")
    assert touch.in_step.is_set() is False
    assert sup.post(Command.CONFIRM, source="operator").accepted
    thread.join(5)
    assert result["state"] is State.COMPLETE
    assert any(e["kind"] == "confirm_request" and "cell clear" in e["prompt"] for e in record.events())


def test_a_resumed_run_skips_the_done_phases_and_keeps_their_results(tmp_path):
    record = RunRecord.create(tmp_path, config_yaml="name: test\n")
    broken = RecordingPhase("estimate", fail=[RuntimeError("simulated crash")])
    first = [RecordingPhase("declutter"), RecordingPhase("explore"), broken]
    sup = _supervisor(record, first)
    thread, _ = _in_thread(sup, hold_exits=True)
    sup.post(Command.START)
    thread.join(5)
    assert sup.state is State.HELD
    record.close()

    again = RecordingPhase("estimate")
    resumed = RunRecord.open(record.path)
    sup2 = _supervisor(resumed, [RecordingPhase("declutter"), RecordingPhase("explore"), again])
    assert sup2.phase_index == 2 and sup2.results["explore"]["steps"] == 2
    thread, result = _in_thread(sup2)
    sup2.post(Command.START)
    thread.join(5)
    assert result["state"] is State.COMPLETE and again.runs == 1
    seqs = [e["seq"] for e in resumed.events()]
    assert seqs == list(range(1, len(seqs) + 1))  # one log across both processes
    resumed.close()


def test_plain_console_lines_show_phase_actions_and_state(record):
    import io

    from controller.supervisor.console import ConsoleProgress

    out = io.StringIO()
    progress = ConsoleProgress(list(PHASES[:2]), stream=out, live=False)
    sup = _supervisor(record, [RecordingPhase(p) for p in PHASES[:2]], listeners=[progress])
    thread, result = _in_thread(sup)
    sup.post(Command.START)
    thread.join(5)
    progress.close()
    text = out.getvalue()
    assert result["state"] is State.COMPLETE
    assert "state idle -> starting" in text and "phase 2/2 explore (attempt 1)" in text
    assert "explore: touch #2" in text and "state completing -> complete" in text
    assert progress.eta_s() == 0.0


def test_typed_commands_reach_the_supervisor(record):
    import io

    from controller.supervisor.operator_input import parse_command, read_commands

    assert parse_command(" H\n") is Command.HOLD and parse_command("abort") is Command.ABORT
    gate = threading.Event()
    explore = RecordingPhase("explore", gate=gate)
    sup = _supervisor(record, [explore])
    thread, result = _in_thread(sup)
    sup.post(Command.START)
    assert explore.in_step.wait(5)
    said = []
    read_commands(io.StringIO("hold\nfly\n"), sup, echo=said.append).join(5)
    wait_for(lambda: sup.state is State.HELD)
    assert said[0] == "hold: accepted" and "unknown command 'fly'" in said[1]
    sup.post(Command.ABORT)
    thread.join(5)
