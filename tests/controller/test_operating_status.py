"""The status on cell/<id>/status over real Zenoh sessions on loopback: one status per event with a
gap-free seq over a whole cycle, a late viewer gets the current state, device liveliness tokens
come and go with the devices' health, and a viewer tells a gap from a repeat."""

import threading

import pytest

from controller.operating import CellClient, StatusFollower, attach
from controller.supervisor import Command, RunRecord, State, Supervisor
from tests.controller.operating_support import operating_config
from tests.controller.supervisor_support import RecordingPhase, ScriptedDevices, wait_for

PHASES = ("declutter", "explore", "reconstruct", "estimate", "calibrate")


@pytest.fixture
def record(tmp_path):
    rec = RunRecord.create(tmp_path, config_yaml="name: test\n", label="t")
    yield rec
    rec.close()


def _run(sup):
    result = {}
    thread = threading.Thread(target=lambda: result.update(state=sup.run(timeout_s=30)), daemon=True)
    thread.start()
    return thread, result


def test_status_seq_is_gap_free_over_a_whole_cycle_and_a_late_viewer_sees_the_current_state(sim_config, record):
    config = operating_config(sim_config)
    devices = ScriptedDevices()
    sup = Supervisor([RecordingPhase(p) for p in PHASES], devices, record, watch_period_s=0.01)
    with attach(sup, config, record) as operating:
        endpoint, cell = config.operating.client_endpoint(), operating.cell_id
        seen, alive = [], {}
        with CellClient(endpoint, cell) as viewer:
            viewer.follow(seen.append, lambda name, up: alive.__setitem__(name, up))
            first = viewer.status()  # also proves the subscription's declaration reached the supervisor
            wait_for(lambda: alive.get("supervisor") and alive.get("device/ur5"), what="liveliness tokens")
            thread, result = _run(sup)
            assert sup.post(Command.START, source="test").accepted
            thread.join(20)
            assert result["state"] is State.COMPLETE
            wait_for(lambda: seen and seen[-1]["seq"] == operating.status.seq, what="the last status")
        seqs = [s["seq"] for s in seen]
        assert seqs == list(range(seqs[0], seqs[-1] + 1)) and seqs[0] <= first["seq"] + 1  # no gap, from the join on
        events = [e for e in record.events() if e["seq"] >= seen[0]["event"].get("seq", 0)]
        assert len(seen) >= len([e for e in events if e["kind"] != "recording"])  # one status per event at least
        assert seen[-1]["state"] == "complete" and seen[-1]["progress"]["done"] == list(PHASES)
        assert seen[-1]["progress"]["fraction"] == 1.0 and seen[-1]["health"]["ur5"]["ok"] is True
        explore = [s for s in seen if s["phase"] == "explore" and s["event"]["kind"] == "action"]
        assert explore and explore[-1]["progress"]["actions"] == {"touch": 2}

        with CellClient(endpoint, cell) as late:  # joins after everything happened
            now = late.status()
        assert now["state"] == "complete" and now["seq"] == seen[-1]["seq"] and now["run"] == record.path.name


def test_device_tokens_follow_health_and_faults_show_as_last_error(sim_config, record):
    config = operating_config(sim_config)
    devices = ScriptedDevices()
    gate = threading.Event()
    sup = Supervisor([RecordingPhase("explore", steps=5, gate=gate)], devices, record, watch_period_s=0.01)
    with attach(sup, config, record) as operating:
        alive, seen = {}, []
        with CellClient(config.operating.client_endpoint(), operating.cell_id) as viewer:
            viewer.follow(seen.append, lambda name, up: alive.__setitem__(name, up))
            wait_for(lambda: alive.get("device/panda") is True, what="panda token")
            thread, _ = _run(sup)
            sup.post(Command.START)
            wait_for(lambda: sup.state is State.EXECUTE, what="execute")
            devices.healthy["panda"] = False  # its state stream went stale
            wait_for(lambda: alive.get("device/panda") is False, what="panda token gone")
            wait_for(lambda: sup.state is State.HELD, what="held on the fault")
            # the status and the tokens travel separately: wait for the status that says both
            wait_for(lambda: seen and seen[-1]["state"] == "held" and seen[-1]["health"]["panda"]["ok"] is False,
                     what="held status with the panda unhealthy")
            assert "panda stale" in seen[-1]["last_error"]
            assert alive.get("device/ur5") is True
            sup.post(Command.ABORT)
            gate.set()
            thread.join(10)
        assert alive["supervisor"] is True


def test_a_follower_reports_gaps_and_drops_repeats():
    f = StatusFollower()
    assert f.accept({"seq": 5, "run": "r1"}) == (True, "supervisor run r1")
    assert f.accept({"seq": 5, "run": "r1"}) == (False, "")  # the late-join answer repeated
    assert f.accept({"seq": 6, "run": "r1"}) == (True, "")
    show, note = f.accept({"seq": 9, "run": "r1"})
    assert show and "missed 2" in note and f.missed == 2
    assert "a new run" in f.accept({"seq": 1, "run": "r2"})[1]
