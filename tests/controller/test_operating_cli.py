"""The operator's commands from other processes against `cell run`'s job (run_cycle with the
supervisor's operating session): `cell status --follow` sees the run live, `cell hold`, `cell resume`
and `cell abort` act on it; `cell certs` and `cell replay` from the command line."""

import json
import subprocess
import sys
import threading

from controller.cycle import Job, run_cycle
from controller.supervisor import State
from tests.controller.operating_support import REPO, operating_config
from tests.controller.supervisor_support import RecordingPhase, ScriptedDevices, wait_for


def _cell(*args, timeout=60, **kwargs):
    return subprocess.run([sys.executable, "-m", "controller.cli", *args], cwd=REPO, capture_output=True, text=True,
                          timeout=timeout, **kwargs)


def test_status_follow_shows_a_run_live_and_hold_resume_abort_act_on_it(sim_config, tmp_path):
    config = operating_config(sim_config, record=True)
    config = config.model_copy(update={"supervisor": config.supervisor.model_copy(update={"on_hold": "wait"})})
    endpoint, cell = config.operating.client_endpoint(), config.name
    where = ["--endpoint", endpoint, "--cell", cell]
    gate = threading.Event()
    explore = RecordingPhase("explore", steps=50, gate=gate)
    outcome = {}
    job = threading.Thread(target=lambda: outcome.update(o=run_cycle(
        config, Job(sim=True, seed=1, stack="direct"), runs_dir=tmp_path, interactive=False,
        build_devices=lambda c, j, d: ScriptedDevices(), build_phases=lambda c, j, d: [explore])), daemon=True)
    job.start()
    assert explore.in_step.wait(20)
    follow = subprocess.Popen([sys.executable, "-m", "controller.cli", "status", "--follow", "--json", "--until-final",
                               "--seconds", "60", *where], cwd=REPO, stdout=subprocess.PIPE, text=True)
    seen: list[str] = []
    reader = threading.Thread(target=lambda: seen.extend(follow.stdout), daemon=True)
    reader.start()
    try:
        # the follower must be watching before the first command, or it only ever sees the later states
        wait_for(lambda: any('"execute"' in line for line in list(seen)), timeout_s=30,
                 what="the follower's first status")
        hold = _cell("hold", "--json", *where)
        assert hold.returncode == 0 and json.loads(hold.stdout)["state"] == "holding", hold.stderr
        refused = _cell("reset", *where)
        assert refused.returncode == 1 and "refused" in refused.stdout and "not possible while" in refused.stdout
        resume = _cell("resume", "--json", *where, "--timeout", "5")
        if json.loads(resume.stdout)["accepted"] is False:  # still holding: the reply names it; ask again once held
            assert "wait until it settles" in json.loads(resume.stdout)["reason"]
            resume = _cell("resume", "--json", *where)
        assert json.loads(resume.stdout)["state"] == "unholding", resume.stdout
        wait_for(lambda: "execute" in [e["to"] for e in _states(tmp_path)][3:], timeout_s=10, what="execute again")
        abort = _cell("abort", "--json", *where)
        assert json.loads(abort.stdout)["state"] == "aborting"
        gate.set()
        job.join(20)
        follow.wait(timeout=30)
        reader.join(5)
        out = "".join(seen)
    finally:
        gate.set()
        if follow.poll() is None:
            follow.kill()
    assert outcome["o"].state is State.ABORTED
    lines = [json.loads(line) for line in out.splitlines()]
    statuses = [s for s in lines if "seq" in s and "state" in s]
    seqs = [s["seq"] for s in statuses]
    assert seqs == list(range(seqs[0], seqs[-1] + 1)) and not [n for n in lines if "missed" in n.get("note", "")]
    states = [s["state"] for s in statuses]
    order = ["execute", "holding", "held", "unholding", "execute", "aborting", "aborted"]
    it = iter(states)
    assert all(any(s == want for s in it) for want in order), states
    assert {"alive": "supervisor", "up": True} in lines and {"alive": "device/ur5", "up": True} in lines
    assert (outcome["o"].run_dir / "run.rrd").is_file()


def _states(runs_dir):
    events = []
    for log in runs_dir.glob("*/events.jsonl"):
        events += [json.loads(line) for line in log.read_text().splitlines() if line.strip()]
    return [e for e in events if e["kind"] == "state"]


def test_cell_certs_and_cell_replay_from_the_command_line(tmp_path, sim_config):
    done = _cell("certs", "--out", str(tmp_path / "pki"), "--cell", "c1", "--operators", "ann,bo", "--viewers", "cy",
                 "--days", "1")
    assert done.returncode == 0, done.stderr
    names = sorted(p.name for p in (tmp_path / "pki").iterdir())
    assert names == sorted(["ca.pem", "ca.key", "supervisor.pem", "supervisor.key", "bridge.pem", "bridge.key",
                            "operator-ann.pem", "operator-ann.key", "operator-bo.pem", "operator-bo.key",
                            "viewer-cy.pem", "viewer-cy.key"])
    assert "operators: ['ann', 'bo']" in done.stdout and (tmp_path / "pki" / "ca.key").stat().st_mode & 0o077 == 0
    again = _cell("certs", "--out", str(tmp_path / "pki"))
    assert again.returncode == 1 and "--force" in again.stderr

    outcome = run_cycle(sim_config, Job(sim=True, seed=2, stack="direct"), runs_dir=tmp_path / "runs", interactive=False,
                        build_devices=lambda c, j, d: ScriptedDevices(),
                        build_phases=lambda c, j, d: [RecordingPhase("explore")])
    (outcome.run_dir / "run.rrd").unlink(missing_ok=True)
    replay = _cell("replay", str(outcome.run_dir), "--no-open", env={"PATH": "/usr/bin:/bin"})
    assert replay.returncode == 0, replay.stderr
    assert "# Cycle report" in replay.stdout and "| explore | 1 |" in replay.stdout
    assert "recording written" in replay.stdout and f"rerun {outcome.run_dir / 'run.rrd'}" in replay.stdout
    assert (outcome.run_dir / "run.rrd").is_file()
    missing = _cell("replay", str(tmp_path))
    assert missing.returncode == 1 and "not a run directory" in missing.stderr
