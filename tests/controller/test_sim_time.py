"""Simulated robot time beside wall time: the supervisor records both per phase (the devices'
``sim_time_s``), the report sums them per cycle, and the report's figures come from the run's files."""

import json

import numpy as np

from controller.report import cycle_record, markdown
from controller.report_figures import write_figures
from controller.supervisor import Command, RunRecord, State, Supervisor
from tests.controller.supervisor_support import ScriptedDevices


class ClockedDevices(ScriptedDevices):
    """Devices with a simulated clock that only the phases move."""

    def __init__(self):
        super().__init__()
        self.t = 100.0

    def sim_time_s(self):
        return self.t


class MovesRobots:
    def __init__(self, name, devices, robot_s):
        self.name, self.devices, self.robot_s = name, devices, robot_s

    def enter(self, ctx):
        pass

    def run(self, ctx):
        ctx.action("move")
        self.devices.t += self.robot_s  # the robots took this long in simulated time
        return {}

    def exit(self, ctx):
        pass


def test_each_phase_records_its_simulated_robot_time_beside_its_wall_time(tmp_path):
    record = RunRecord.create(tmp_path, config_yaml="name: t\n")
    devices = ClockedDevices()
    sup = Supervisor([MovesRobots("declutter", devices, 12.5), MovesRobots("explore", devices, 30.0)], devices,
                     record, watch_period_s=0.01)
    sup.post_nowait(Command.START, source="test")
    assert sup.run(timeout_s=10) is State.COMPLETE
    assert sup.results["declutter"]["sim_s"] == 12.5 and sup.results["explore"]["sim_s"] == 30.0
    cycle = cycle_record(record.events())
    assert cycle["phases"]["explore"]["sim_s"] == 30.0 and cycle["sim_s"] == 42.5
    assert cycle["wall_s"] < 5.0  # wall time is measured apart: the robots' 42.5 s took no wall time here
    record.close()


def test_the_real_cell_has_no_simulated_time(tmp_path):
    record = RunRecord.create(tmp_path, config_yaml="name: t\n")
    devices = ScriptedDevices()  # sim_time_s() is None, as on the real cell
    sup = Supervisor([MovesRobots("declutter", ClockedDevices(), 1.0)], devices, record, watch_period_s=0.01)
    sup.post_nowait(Command.START, source="test")
    assert sup.run(timeout_s=10) is State.COMPLETE
    assert sup.results["declutter"]["sim_s"] is None and cycle_record(record.events())["sim_s"] is None
    record.close()


def test_report_figures_come_from_the_run_files_and_are_linked(tmp_path):
    rng = np.random.default_rng(0)
    explore, estimate = tmp_path / "phases" / "explore", tmp_path / "phases" / "estimate"
    explore.mkdir(parents=True)
    estimate.mkdir(parents=True)
    steps = [{"kind": k, "entropy_after_bits": 1000.0 - 50 * i, "new_points": n, "contacted": c}
             for i, (k, n, c) in enumerate([("view", 300, None), ("touch", 12, True), ("touch", 0, False)])]
    (explore / "steps.json").write_text(json.dumps(steps))
    surface = rng.normal(0, 0.04, (4000, 3))
    np.save(explore / "cloud.npy", surface[:300])
    np.save(estimate / "model_world.npy", surface[::2] + 0.002)
    np.save(tmp_path / "truth_surface.npy", surface)
    report = {"results": [{"phase": "explore"}, {"phase": "estimate", "ambiguous": False}],
              "ground_truth": {"adi_m": 0.004, "add_m": 0.003}}
    # Their cost (0.4-1.7 s warm at load 1-8 on the 2-core VM, plus ~1 s to import matplotlib once) is
    # not asserted here: on the shared machine a timing test fails on other jobs' load, not on this code.
    figures = write_figures(tmp_path, report)
    assert figures == ["exploration.png", "estimate.png"]
    assert all((tmp_path / f).stat().st_size > 5000 for f in figures)
    md = markdown({"cell": "c", "job": {"sim": True, "seed": 0}, "results": [], "figures": figures,
                   "cycle": {"phases": {}, "holds": [], "wall_s": 1.0, "sim_s": 2.0, "wall_s_since_first_event": 1.0}})
    assert "![estimate.png](estimate.png)" in md and "2.0 s simulated robot time" in md
