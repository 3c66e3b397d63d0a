"""One whole cycle in sim through the real client stacks: ur_rtde against the fake UR controller
process, the Panda bridge process over Zenoh, pymodbus / python-can / pyserial against the
byte-level fakes of the gripper and both taxel arrays; the world follows the driven robots.
A short scene: two clutter objects, two views and two touches (opaque target)."""

import json
from pathlib import Path

from controller.cycle import Job, run_cycle
from controller.supervisor import State

SEED = 1


def test_a_cycle_through_the_real_client_stacks_completes_and_reports(tmp_path):
    from config.loader import load_config
    from controller.commands.run import _scene_category

    config = load_config(Path(__file__).resolve().parents[2] / "config" / "sim_light.yaml")
    config.simulation.clutter_count = 2
    config.exploration.budget_views, config.exploration.budget_touches = 2, 2
    config.exploration.budget_touches_transparent = 4
    config.operating.enabled = False
    config.supervisor.ambiguity_rounds = 0  # the stack is under test; the loop has test_ambiguity_loop.py
    job = Job(sim=True, seed=SEED, category=_scene_category(config, SEED), stack="protocol")
    outcome = run_cycle(config, job, runs_dir=tmp_path, interactive=False)
    assert outcome.state is State.COMPLETE, outcome.reason
    report = json.loads((outcome.run_dir / "report.json").read_text())
    assert [r["phase"] for r in report["results"]] == ["declutter", "explore", "reconstruct", "estimate"]
    explore = report["results"][1]
    assert explore["points"] > 0 and explore["views"] + explore["touches"] >= 2
    assert 0.0 < report["ground_truth"]["adi_m"] < 0.1
    logs = outcome.run_dir / "logs"
    assert (logs / "panda_bridge.log").exists()  # the bridge ran as the cell's own child process
