"""One whole cycle on the simulated cell under the supervisor, with a crash in its last phase:
the cell holds, nothing recorded is lost, and the resumed run completes without redoing the
robot phases and scores its estimate against the ground truth."""

import json

from controller.cycle import Job, run_cycle
from controller.supervisor import State

SEED = 5  # a scene whose target the declutter phase leaves reachable


def test_a_cycle_in_sim_held_by_a_crash_resumes_and_completes(sim_config, tmp_path, monkeypatch):
    from controller.commands.run import _scene_category
    from controller.phases import estimate

    def crash(self, ctx):
        raise RuntimeError("simulated crash in estimate")

    job = Job(sim=True, seed=SEED, category=_scene_category(sim_config, SEED))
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
    assert explore["views"] >= 1 and explore["points"] > 100
    truth = report["ground_truth"]
    assert truth["category"] == job.category
    assert truth["adi_m"] < 0.02  # the posed model lies on the true surface to within 2 cm
