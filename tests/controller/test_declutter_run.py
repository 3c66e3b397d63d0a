"""The declutter phase end to end in the simulated cell: outcomes, files, execution through the devices."""

import json

import numpy as np
import pytest

from controller.cli import main as cell_main
from controller.phases.declutter.devices import sim_devices
from controller.phases.declutter.execute import execute
from controller.phases.declutter.run import Outcome, move_to_top_view, observe, run_declutter
from controller.phases.declutter import DeclutterPhase
from perception.declutter_graph import build_graph, plan_removals
from perception.target_selector import make_target_selector
from planning.declutter_actions import plan_grasp, plan_push
from tests.declutter_scenes import cell_with, lid, sim_config, target_box
from tests.sim_helpers import box_object


def run(tmp_path, *objects, **declutter):
    config = sim_config(**declutter)
    cell = cell_with(config, *objects)
    with cell:
        return run_declutter(sim_devices(cell, config), config, tmp_path / "run"), cell


def result_file(result):
    return json.loads((result.out_dir / "result.json").read_text())


def test_empty_table(tmp_path):
    result, _ = run(tmp_path)
    assert result.outcome is Outcome.EMPTY_TABLE and "empty" in result.reason
    assert result_file(result)["outcome"] == "empty_table" and (result.out_dir / "view_00.png").exists()


def test_target_not_found(tmp_path):
    result, _ = run(tmp_path, box_object("b1", (0.05, 0.05, 0.05), (0.1, 0.0)))
    assert result.outcome is Outcome.TARGET_NOT_FOUND and result.outcome.operator_action == "ask_operator"


def test_target_fully_hidden(tmp_path):
    result, _ = run(tmp_path, target_box((0.03, 0.03, 0.03), (0.0, 0.0)), lid("roof", (0.3, 0.3, 0.01), (0.0, 0.0), 0.04))
    assert result.outcome is Outcome.TARGET_HIDDEN and "hidden" in result.reason


def test_too_big_to_grasp_and_impossible_to_push(tmp_path):
    # a wide, thin sheet on the target: wider than the stroke, no room above the target to push it off
    result, _ = run(tmp_path, target_box((0.06, 0.06, 0.10)), lid("sheet", (0.18, 0.18, 0.003), (0.07, 0.0), 0.1005))
    assert result.outcome is Outcome.CANNOT_REMOVE, result.reason
    assert "sheet" in result.reason or "object_1" in result.reason
    assert (result.out_dir / "graph.png").exists() and (result.out_dir / "plan.json").exists()


def test_budget_ends_the_phase_with_the_objects_left(tmp_path):
    objs = [target_box(), box_object("a", (0.04, 0.04, 0.06), (0.065, 0.0), colour=(0.9, 0.2, 0.2)),
            box_object("b", (0.04, 0.04, 0.06), (-0.065, 0.0), colour=(0.9, 0.9, 0.1))]
    result, _ = run(tmp_path, *objs, action_budget=1)  # two blockers, one action: never enough
    assert result.outcome is Outcome.BUDGET_EXHAUSTED and len(result.actions) == 1
    assert (result.out_dir / "after_01.png").exists() and result_file(result)["actions"][0]["index"] == 1


def test_a_safety_stop_holds_the_cell_and_keeps_the_files(tmp_path):
    objs = [target_box(), box_object("a", (0.04, 0.04, 0.06), (0.065, 0.0))]
    config = sim_config()
    cell = cell_with(config, *objs)
    with cell:
        devices = sim_devices(cell, config)
        cell.ur5.trigger_protective_stop()
        result = run_declutter(devices, config, tmp_path / "run")
    assert result.outcome is Outcome.HELD and "SafetyStop" in result.reason and result.outcome.operator_action == "abort"
    assert (result.out_dir / "graph.json").exists() and result_file(result)["outcome"] == "held"


def test_a_lone_target_is_free_at_once_and_the_phase_reports_it(tmp_path):
    """The supervisor's phase on a cell whose target stands alone: freed, no action, recorded."""
    import threading
    from types import SimpleNamespace

    from controller.supervisor.phase import PhaseContext
    from controller.supervisor.run_record import RunRecord

    config = sim_config()
    cell = cell_with(config, target_box())
    record = RunRecord.create(tmp_path, config_yaml="")
    with cell:
        d = sim_devices(cell, config)
        devices = SimpleNamespace(config=config, ur5=d.ur5, panda=d.panda, gripper=d.gripper, camera=d.camera,
                                  target_mask_source=d.target_mask_source)
        ctx = PhaseContext("declutter", devices, record, {}, threading.Event(), None, lambda *a, **k: None)
        phase = DeclutterPhase()
        phase.enter(ctx)
        summary = phase.run(ctx)
        phase.exit(ctx)
    assert summary["outcome"] == "freed" and summary["declutter_actions"] == 0 and ctx.actions == {}
    assert summary["transparent_target"] is False
    assert (record.phase_dir("declutter") / "graph.json").exists()
    record.close()


def plan_first(cell, config, kind):
    devices = sim_devices(cell, config)
    devices.gripper.activate()
    move_to_top_view(devices, config)
    selector = make_target_selector(config.declutter.target_selector, devices.target_mask_source)
    _, _, _, seg = observe(devices, config, selector)
    name = plan_removals(build_graph(seg.all_objects, config.declutter))[0].name
    obj = next(o for o in seg.objects if o.name == name)
    others = [o for o in seg.all_objects if o.name != name]
    from controller.phases.declutter.run import _Round
    ctx = _Round(devices, config, None, "graph").context()
    plan, why = plan_grasp(obj, others, ctx) if kind == "grasp" else plan_push(obj, others, seg.target, ctx)
    assert plan is not None, why
    return devices, plan


def test_grasp_executed_through_the_devices_closes_on_the_object(tmp_path):
    config = sim_config()
    cell = cell_with(config, target_box(), box_object("a", (0.04, 0.05, 0.06), (0.065, 0.0)))
    with cell:
        devices, plan = plan_first(cell, config, "grasp")
        record = execute(plan, devices, 1)
    assert record.held is True and record.steps_done[-1] == "release"


@pytest.mark.parametrize("kind", ["grasp", "push"])
def test_an_action_moves_the_right_object_and_only_it(kind):
    config = sim_config()
    cell = cell_with(config, target_box(), box_object("a", (0.04, 0.05, 0.06), (0.065, 0.0)),
                     box_object("far", (0.04, 0.04, 0.05), (-0.2, 0.15)))
    before = {o.name: o.T_world_object.copy() for o in cell.world.objects}
    with cell:
        devices, plan = plan_first(cell, config, kind)
        execute(plan, devices, 1)
    moved = {o.name for o in cell.world.objects if np.linalg.norm(o.T_world_object[:3, 3] - before[o.name][:3, 3]) > 0.01}
    assert moved == {"a"}


def test_cli_writes_graph_plan_and_after_views(tmp_path, capsys):
    cfg = tmp_path / "sim.yaml"
    import yaml
    from config.loader import shipped_path
    data = yaml.safe_load(shipped_path("sim").read_text())
    data["declutter"] = {"action_budget": 1}
    cfg.write_text(yaml.safe_dump(data))
    out = tmp_path / "run"
    code = cell_main(["declutter", "--sim", "--seed", "3", "--out", str(out), "--config", str(cfg)])
    line = capsys.readouterr().out
    assert code in (0, 3) and "declutter seed 3:" in line
    for name in ("graph.json", "plan.json", "graph.png", "view_00.png", "result.json"):
        assert (out / name).exists(), name
    result = json.loads((out / "result.json").read_text())
    assert len(list(out.glob("after_*.png"))) == len(result["actions"])
    assert cell_main(["declutter", "--out", str(out)]) == 1  # without --sim: refused with the reason


def test_jaws_stopping_wider_than_the_object_release_it_and_report_no_hold(tmp_path):
    """The jaws stop on something wider than the object planned for (bench seed 4 before the fix: they
    closed on the target under a lid and carried it away): they open at once and nothing is carried."""
    config = sim_config()
    cell = cell_with(config, target_box(), box_object("a", (0.04, 0.05, 0.06), (0.065, 0.0)))
    with cell:
        devices, plan = plan_first(cell, config, "grasp")
        plan.detail["width_m"] = 0.015  # as if a 15 mm object were expected between the jaws
        before = cell.world.object("a").T_world_object.copy()
        record = execute(plan, devices, 1)
        after = cell.world.object("a").T_world_object
    assert record.held is False and "wider" in record.note and record.steps_done[-1] == "withdraw"
    assert np.linalg.norm(after[:3, 3] - before[:3, 3]) < 0.005 and cell.gripper.held is None


def test_a_target_moved_by_an_action_holds_the_phase_with_the_reason(tmp_path, monkeypatch):
    """An action that moves the target (here: the world moves it 3 cm while a push runs) is seen in the
    next top view; the phase ends held and says which action and by how much."""
    import controller.phases.declutter.run as run_module

    config = sim_config()
    cell = cell_with(config, target_box(), box_object("a", (0.04, 0.04, 0.06), (0.065, 0.0)))
    real_execute = run_module.execute

    def execute_and_knock(plan, devices, index):
        record = real_execute(plan, devices, index)
        T = cell.world.target.T_world_object.copy()
        T[0, 3] -= 0.03
        cell.world.set_pose("target", T)
        return record

    monkeypatch.setattr(run_module, "execute", execute_and_knock)
    with cell:
        result = run_declutter(sim_devices(cell, config), config, tmp_path / "run")
    assert result.outcome is Outcome.HELD and "target moved" in result.reason and "action 1" in result.reason
    assert result.outcome.operator_action == "abort" and len(result.actions) == 1
    assert 0.02 < result_file(result)["actions"][0]["target_shift_m"] < 0.04


def test_an_undisturbed_target_reads_under_the_limit_between_views(tmp_path):
    objs = [target_box(), box_object("a", (0.04, 0.04, 0.06), (0.065, 0.0))]
    result, _ = run(tmp_path, *objs)
    assert result.outcome is Outcome.FREED and result.actions, result.reason
    shifts = [a["target_shift_m"] for a in result_file(result)["actions"]]
    assert all(s is not None and s < 0.005 for s in shifts)
