"""Every operator command from a second process over Zenoh, in every state the cell rests in long
enough to be asked: the supervisor's own reply comes back (accepted with the new state, or refused
with the transition table's reason). Clearing and resetting end in the same event-loop turn that
enters them, so no remote command can arrive there; the table test covers them."""

import threading

import pytest
import zenoh

from controller.operating import CommandServer
from controller.operating.session import supervisor_config
from controller.supervisor import Command, RunRecord, State, Supervisor, next_state, refusal
from tests.controller.operating_support import GatedDevices, Station, operating_config
from tests.controller.supervisor_support import RecordingPhase, wait_for

CELL = "cmdtest"
REACHABLE = [State.IDLE, State.STARTING, State.EXECUTE, State.HOLDING, State.HELD, State.UNHOLDING, State.COMPLETING,
             State.COMPLETE, State.STOPPING, State.STOPPED, State.ABORTING, State.ABORTED]


@pytest.fixture(scope="module")
def link(sim_config):
    """The supervisor's operating session and a station process connected to it."""
    op = operating_config(sim_config).operating
    session = zenoh.open(supervisor_config(op))
    station = Station(op.client_endpoint(), CELL)
    yield session, station
    station.close()
    session.close()


class Setup:
    """A fresh supervisor serving commands on the shared session, driven into ``state``."""

    def __init__(self, session, tmp_path, state: State):
        self.devices, self.gate, self.complete_gate = GatedDevices(), threading.Event(), threading.Event()
        self.complete_gate.set()
        self.record = RunRecord.create(tmp_path, config_yaml="name: t\n", label=state.value)
        quick = state in (State.COMPLETING, State.COMPLETE)
        self.phase = RecordingPhase("explore", steps=2, gate=None if quick else self.gate)
        self.sup = Supervisor([self.phase], self.devices, self.record, watch_period_s=0.01,
                              on_complete=lambda s: self.complete_gate.wait(20))
        self.server = CommandServer(session, CELL, self.sup)
        self._stop = threading.Event()
        self.thread = threading.Thread(target=self._serve, daemon=True)
        self.thread.start()
        self._drive(state)
        assert self.sup.state is state

    def _serve(self):  # keeps the event loop answering in final states too, like a supervisor that stays up
        while not self._stop.is_set():
            self.sup.run(timeout_s=60)

    def _post(self, command):
        assert self.sup.post(command, source="test").accepted

    def _drive(self, state):
        sup, dev = self.sup, self.devices
        wait = lambda s: wait_for(lambda: sup.state is s, what=s.value)  # noqa: E731
        if state is State.IDLE:
            return
        if state is State.STARTING:
            dev.close_gate("start")
            self._post(Command.START)
            return dev.entered["start"].wait(5)
        if state is State.COMPLETING:
            self.complete_gate.clear()
        self._post(Command.START)
        if state in (State.COMPLETING, State.COMPLETE):
            return wait(state)
        assert self.phase.in_step.wait(5)
        if state is State.EXECUTE:
            return
        first, acting, gate = {State.HOLDING: (Command.HOLD, True, "stop_motion"),
                               State.HELD: (Command.HOLD, False, ""),
                               State.UNHOLDING: (Command.HOLD, False, ""),
                               State.STOPPING: (Command.STOP, True, "safe_home"),
                               State.STOPPED: (Command.STOP, False, ""),
                               State.ABORTING: (Command.ABORT, True, "safe_home"),
                               State.ABORTED: (Command.ABORT, False, "")}[state]
        if acting:
            dev.close_gate(gate)
        self._post(first)
        if acting:
            return dev.entered[gate].wait(5)
        if state is State.UNHOLDING:
            wait(State.HELD)
            dev.close_gate("unholding")
            self._post(Command.RESUME)
            return dev.entered["unholding"].wait(5)
        wait(state)

    def close(self):
        self.devices.open_all()
        self.complete_gate.set()
        self.gate.set()
        self._stop.set()
        self.sup.post_nowait(Command.ABORT, source="test teardown")
        self.thread.join(10)
        self.server.close()
        self.record.close()


@pytest.mark.parametrize("state", REACHABLE, ids=[s.value for s in REACHABLE])
def test_every_command_in_every_state_from_a_second_process(link, tmp_path, state):
    session, station = link
    commands = [c for c in Command if c is not Command.CONFIRM]
    refused = [c for c in commands if next_state(state, c) is None] + [Command.CONFIRM]
    setup = Setup(session, tmp_path / "refused", state)
    try:
        for command in refused:
            reply = station.send(command.value)
            assert reply == dict(reply, command=command.value, accepted=False, state=state.value,
                                 reason=refusal(state, command)), reply
            assert setup.sup.state is state  # a refused command changes nothing
        sources = [e["source"] for e in setup.record.events() if e["kind"] == "command" and e["source"] != "test"]
        assert sources == ["zenoh:station"] * len(refused)
    finally:
        setup.close()
    for command in [c for c in commands if next_state(state, c) is not None]:
        setup = Setup(session, tmp_path / command.value, state)
        try:
            reply = station.send(command.value)
            assert reply == dict(reply, command=command.value, accepted=True, state=next_state(state, command).value,
                                 reason=""), (command, reply)
        finally:
            setup.close()


def test_confirm_answers_a_pending_operator_confirmation(link, tmp_path):
    session, station = link
    devices = GatedDevices()
    record = RunRecord.create(tmp_path, config_yaml="name: t\n", label="confirm")
    phase = RecordingPhase("explore", confirm="first touch on the target?")
    sup = Supervisor([phase], devices, record, watch_period_s=0.01)
    server = CommandServer(session, CELL, sup)
    thread = threading.Thread(target=lambda: sup.run(timeout_s=30), daemon=True)
    thread.start()
    try:
        sup.post(Command.START)
        wait_for(lambda: sup.gate.pending, what="the confirmation request")
        reply = station.send("confirm")
        assert reply["accepted"] and reply["state"] == "execute"
        thread.join(10)
        assert sup.state is State.COMPLETE and phase.runs == 1
    finally:
        sup.post_nowait(Command.ABORT, source="teardown")
        server.close()
        record.close()


def test_an_unknown_command_is_refused_with_the_known_ones(link, tmp_path):
    session, station = link
    record = RunRecord.create(tmp_path, config_yaml="name: t\n", label="unknown")
    sup = Supervisor([RecordingPhase("explore")], GatedDevices(), record)
    server = CommandServer(session, CELL, sup)
    try:
        reply = station.send("launch")
        assert not reply["accepted"] and "unknown command 'launch'" in reply["reason"] and "hold" in reply["reason"]
    finally:
        server.close()
        record.close()
