"""One whole cycle on the simulated cell under the supervisor, with a crash in its last phase:
the cell holds, nothing recorded is lost, and the resumed run completes without redoing the
robot phases and scores its estimate against the ground truth."""

import json
from pathlib import Path

from controller.cycle import Job, run_cycle
from controller.supervisor import State

SEED = 1  # the main job's scene (make run): config/sim_light.yaml


def test_a_cycle_in_sim_held_by_a_crash_resumes_and_completes(tmp_path, monkeypatch):
    from config.loader import load_config
    from controller.commands.run import _scene_category
    from controller.phases import estimate

    sim_config = load_config(Path(__file__).resolve().parents[2] / "config" / "sim_light.yaml")
    sim_config.supervisor.ambiguity_rounds = 0  # resume is under test here; the loop has test_ambiguity_loop.py

    def crash(self, ctx):
        raise RuntimeError("simulated crash in estimate")

    job = Job(sim=True, seed=SEED, category=_scene_category(sim_config, SEED), stack="direct")
    with monkeypatch.context() as m:
        m.setattr(estimate.EstimatePhase, "run", crash)
        held = run_cycle(sim_config, job, runs_dir=tmp_path, interactive=False)
    assert held.state is State.HELD and "simulated crash" in held.reason
    done = sorted(p.name for p in (held.run_dir / "phases").iterdir() if (p / "done.json").exists())
    assert done == ["declutter", "explore", "reconstruct"]

    resumed = run_cycle(sim_config, job, runs_dir=tmp_path, resume=held.run_dir, interactive=False)
    assert resumed.state is State.COMPLETE, resumed.reason
    events = [json.loads(line) for line in (held.run_dir / "events.jsonl").read_text().splitlines()]
    assert [e["seq"] for e in events] == list(range(1, len(events) + 1))  # one log across both processes
    entered = [e["phase"] for e in events if e["kind"] == "phase_enter"]
    assert entered.count("explore") == 1 and entered.count("estimate") == 2
    report = json.loads((held.run_dir / "report.json").read_text())
    assert [r["phase"] for r in report["results"]] == ["declutter", "explore", "reconstruct", "estimate"]
    explore = report["results"][1]
    assert explore["views"] + explore["touches"] >= 3 and explore["points"] > 0
    truth = report["ground_truth"]
    assert truth["category"] == job.category
    # scored against the truth; how good the estimate is, is the pipeline's figure, not this test's
    assert 0.0 < truth["adi_m"] < 0.1 and isinstance(truth["success"], bool)
