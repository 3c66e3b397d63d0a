"""``cell run``'s job around the supervisor: a run directory with the config, job and report;
a held run ends the process held and resumes where it stopped; devices always closed."""

import json

from controller.cycle import Job, run_cycle
from controller.supervisor import State
from tests.controller.supervisor_support import RecordingPhase, ScriptedDevices


def _factories(phases, devices):
    return dict(build_devices=lambda config, job, run_dir: devices,
                build_phases=lambda config, job, devs: phases)


def test_a_cycle_writes_its_run_directory_and_report(sim_config, tmp_path):
    devices = ScriptedDevices()
    phases = [RecordingPhase(p) for p in ("declutter", "explore", "estimate")]
    outcome = run_cycle(sim_config, Job(sim=True, seed=3, stack="direct"), runs_dir=tmp_path, interactive=False,
                        **_factories(phases, devices))
    assert outcome.state is State.COMPLETE and outcome.exit_code == 0
    run = outcome.run_dir
    assert (run / "config.yaml").is_file() and (run / "version.txt").read_text().strip()
    report = json.loads((run / "report.json").read_text())
    assert report["outcome"] == "complete" and [r["phase"] for r in report["results"]] == ["declutter", "explore", "estimate"]
    assert report["cycle"]["phases"]["explore"]["attempts"] == 1
    assert "| explore | 1 |" in (run / "report.md").read_text()
    assert devices.calls["close"] == 1


def test_a_held_run_exits_held_and_resumes_from_the_failed_phase(sim_config, tmp_path):
    devices = ScriptedDevices()
    failing = [RecordingPhase("declutter"), RecordingPhase("explore", fail=[RuntimeError("camera unplugged")])]
    outcome = run_cycle(sim_config, Job(sim=True, seed=3, stack="direct"), runs_dir=tmp_path, interactive=False,
                        **_factories(failing, devices))
    assert outcome.state is State.HELD and outcome.exit_code == 3 and "camera unplugged" in outcome.reason
    assert devices.calls["close"] == 1 and not (outcome.run_dir / "report.json").exists()

    again = [RecordingPhase("declutter"), RecordingPhase("explore")]
    resumed = run_cycle(sim_config, Job(sim=True, seed=99, stack="direct"), runs_dir=tmp_path, resume=outcome.run_dir,
                        interactive=False, **_factories(again, ScriptedDevices()))
    assert resumed.state is State.COMPLETE and resumed.run_dir == outcome.run_dir
    assert again[0].runs == 0 and again[1].runs == 1
    report = json.loads((outcome.run_dir / "report.json").read_text())
    assert report["job"]["seed"] == 3  # the job the run was started with, not the new arguments
