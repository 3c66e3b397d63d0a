"""The ambiguity loop: an ambiguous estimate sends the cycle back to explore for touches that
separate its hypotheses, then reconstruct and estimate again, at most ``ambiguity_rounds`` times;
the report counts the rounds."""

import json
from types import SimpleNamespace

import numpy as np
import pytest

from config.loader import load_config, shipped_path
from controller.cycle import Job, policies, run_cycle
from controller.phases.cycle import cycle_phases
from controller.phases.estimate import EstimatePhase
from controller.phases.reconstruct import ReconstructPhase
from controller.phases.rounds import ambiguity_rounds, final_estimate, round_names, stage_of
from controller.phases.separate import SeparatingTouchesPhase
from controller.supervisor import RunRecord, State
from core.transforms import make_T
from perception.registration import Hypothesis


def test_round_phases_follow_the_estimate_and_take_their_stage_limits():
    cfg = load_config(shipped_path("sim"))
    cfg.supervisor.ambiguity_rounds = 2
    names = [p.name for p in cycle_phases(cfg, Job(sim=True, seed=0, category="mug"), None)]
    assert names == ["declutter", "explore", "reconstruct", "estimate", *round_names(2)]
    assert names[4:7] == ["explore.r1", "reconstruct.r1", "estimate.r1"] and stage_of("estimate.r2") == "estimate"
    cfg.supervisor.phases["explore"].timeout_s = 123.0
    assert policies(cfg)["explore.r2"].timeout_s == 123.0


def test_the_answer_is_the_last_estimate_that_ran():
    results = {"estimate": {"ambiguous": True}, "explore.r1": {"touches": 2}, "estimate.r1": {"ambiguous": True},
               "explore.r2": {"touches": 1}, "estimate.r2": {"ambiguous": False}}
    assert final_estimate(results) == "estimate.r2" and ambiguity_rounds(results) == 2
    results["explore.r2"] = {"skipped": True}
    results["estimate.r2"] = {"skipped": True}
    assert final_estimate(results) == "estimate.r1" and ambiguity_rounds(results) == 1


def test_a_round_after_an_unambiguous_estimate_is_skipped_without_touching_anything(tmp_path):
    record = RunRecord.create(tmp_path, config_yaml="{}")
    devices = SimpleNamespace()  # any device access would raise AttributeError
    ctx = SimpleNamespace(results={"estimate": {"ambiguous": False}}, record=record, devices=devices,
                          action=lambda *a, **k: pytest.fail("a skipped round took an action"))
    out = SeparatingTouchesPhase(1).run(ctx)
    assert out["skipped"] and "not ambiguous" in out["reason"]
    ctx.results["explore.r1"] = out
    assert ReconstructPhase("mug", 1).run(ctx)["skipped"]
    ctx.results["reconstruct.r1"] = {"skipped": True}
    assert EstimatePhase(0, 1).run(ctx)["skipped"]
    record.close()


def always_ambiguous(monkeypatch):
    """A registration that always comes back ambiguous: the model placed on the scene's centroid and a
    rival turned half a turn about the vertical (the stand-in for a scene that does not pin the pose
    down, such as a mug seen without its handle). Cheap: the loop's wiring is under test, not S-TIQF."""
    from controller.phases import estimate
    from perception.registration import Registration

    calls = []

    def register(model, scene, *args, **kwargs):
        centre = scene.mean(axis=0)
        best = make_T(np.eye(3), centre - model.mean(axis=0))
        half_turn = np.diag([-1.0, -1.0, 1.0])
        rival = make_T(half_turn, centre - half_turn @ model.mean(axis=0))
        hypotheses = [Hypothesis(best, np.ones(3), 0.004, 0.6), Hypothesis(rival, np.ones(3), 0.0042, 0.55, 180.0, 0.0)]
        calls.append(len(scene))
        return Registration(best, np.ones(3), 0.004, 1, True, 0.0, "stub", {}, hypotheses, None, True,
                            "rival hypothesis (stubbed)")

    monkeypatch.setattr(estimate, "register", register)
    return calls


def test_an_ambiguous_estimate_explores_again_once_per_round_and_the_report_counts_it(tmp_path, monkeypatch):
    cfg = load_config(shipped_path("sim"))
    cfg.simulation.clutter_count = cfg.simulation.resting_on_target = cfg.simulation.leaning_on_target = 0
    cfg.simulation.target_category, cfg.simulation.target_material = "mug", "opaque"
    ex = cfg.exploration
    ex.budget_views, ex.budget_touches, ex.budget_touches_transparent, ex.view_candidates = 1, 1, 2, 8
    cfg.supervisor.ambiguity_rounds, cfg.supervisor.ambiguity_touches = 1, 2
    cfg.operating.enabled = False
    calls = always_ambiguous(monkeypatch)
    outcome = run_cycle(cfg, Job(sim=True, seed=3, category="mug", stack="direct"), runs_dir=tmp_path,
                        interactive=False)
    assert outcome.state is State.COMPLETE, outcome.reason
    events = [json.loads(line) for line in (outcome.run_dir / "events.jsonl").read_text().splitlines()]
    entered = [e["phase"] for e in events if e["kind"] == "phase_enter"]
    assert entered.count("explore.r1") == 1 and "explore.r2" not in entered  # bounded: one round configured
    touches = [e for e in events if e["kind"] == "action" and e["phase"] == "explore.r1"]
    assert 1 <= len(touches) <= 2 and all(e["disagreement_m"] > 0 for e in touches)
    report = json.loads((outcome.run_dir / "report.json").read_text())
    round_cloud = np.load(outcome.run_dir / "phases" / "explore.r1" / "cloud.npy")
    first_cloud = np.load(outcome.run_dir / "phases" / "explore" / "cloud.npy")
    assert np.array_equal(round_cloud[:len(first_cloud)], first_cloud)  # the round adds to the cloud
    added = report["results"][[r["phase"] for r in report["results"]].index("explore.r1")]["new_points"]
    assert added == len(round_cloud) - len(first_cloud)
    # On this scene the round's touches have met nothing so far (touches push the target: README, pipeline
    # benchmark); the round's registration on a grown cloud has its own test below.
    final = "estimate.r1" if added else "estimate"  # a round that added nothing is not registered again
    assert calls == [len(first_cloud), len(round_cloud)] if added else calls == [len(first_cloud)]
    assert report["ambiguity"] == {"rounds": 1, "max_rounds": 1, "final_estimate": final,
                                   "final_ambiguous": True, "final_reason": "rival hypothesis (stubbed)"}
    assert report["ground_truth"]["estimate_phase"] == final
    assert report["figures"] == ["exploration.png", "estimate.png"]
    assert "back to explore 1 time(s)" in (outcome.run_dir / "report.md").read_text()
    pose = json.loads((outcome.run_dir / "phases" / "estimate" / "pose.json").read_text())
    assert len(pose["hypotheses"]) == 2 and np.asarray(pose["hypotheses"][1]["T_world_model"]).shape == (4, 4)


def test_an_empty_explored_cloud_holds_at_once_with_the_explore_summary_and_is_not_retried(tmp_path):
    from controller.phases.reconstruct import ExploredTooLittle
    from controller.supervisor import PhasePolicy

    record = RunRecord.create(tmp_path, config_yaml="{}")
    record.write_array("explore", "cloud.npy", np.zeros((0, 3)))
    ctx = SimpleNamespace(results={"explore": {"views": 0, "touches": 0, "stopped": "low_gain", "transparent": True}},
                          record=record)
    with pytest.raises(ExploredTooLittle, match="0 points.*touches 0, stopped low_gain, transparent True"):
        ReconstructPhase("mug").run(ctx)
    assert not isinstance(ExploredTooLittle("x"), PhasePolicy().retry_on)  # a retry would read the same cloud
    record.close()


def test_a_round_whose_touches_added_nothing_ends_the_loop_without_registering_again(tmp_path):
    record = RunRecord.create(tmp_path, config_yaml="{}")
    ctx = SimpleNamespace(results={"estimate": {"ambiguous": True}, "explore.r1": {"touches": 3, "new_points": 0}},
                          record=record, devices=SimpleNamespace(),
                          action=lambda *a, **k: pytest.fail("an ended loop took an action"))
    ctx.results["reconstruct.r1"] = ReconstructPhase("mug", 1).run(ctx)
    assert ctx.results["reconstruct.r1"] == {"skipped": True, "reason": "explore.r1 added no point to the cloud"}
    ctx.results["estimate.r1"] = EstimatePhase(0, 1).run(ctx)
    assert ctx.results["estimate.r1"]["skipped"] and "added no point" in ctx.results["estimate.r1"]["reason"]
    out = SeparatingTouchesPhase(2).run(ctx)
    assert out["skipped"] and "added no point" in out["reason"]
    ctx.results["explore.r2"] = out
    assert final_estimate(ctx.results) == "estimate" and ambiguity_rounds(ctx.results) == 1
    record.close()


def test_a_round_estimate_registers_the_round_reconstruction_onto_the_round_cloud(tmp_path, monkeypatch):
    record = RunRecord.create(tmp_path, config_yaml="{}")
    rng = np.random.default_rng(0)
    record.write_array("explore.r1", "cloud.npy", rng.normal(0, 0.03, (50, 3)))
    record.write_array("reconstruct.r1", "canonical.npy", rng.normal(0, 1.0, (300, 3)))
    record.write_json("reconstruct.r1", "canonical.json", {"scale_m": 0.02})
    calls = always_ambiguous(monkeypatch)
    ctx = SimpleNamespace(results={"reconstruct.r1": {"points_out": 300}}, record=record,
                          checkpoint=lambda: None)
    out = EstimatePhase(0, 1).run(ctx)
    assert calls == [50] and out["ambiguous"] and out["scene_points"] == 50
    pose = record.read_json("estimate.r1", "pose.json")
    posed = record.read_array("estimate.r1", "model_world.npy")
    assert len(pose["hypotheses"]) == 2 and posed.shape == (300, 3)
    assert np.allclose(posed.mean(axis=0), record.read_array("explore.r1", "cloud.npy").mean(axis=0))
    record.close()
