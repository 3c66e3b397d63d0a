"""One whole cycle in sim through the real client stacks: ur_rtde against the fake UR controller
process, the Panda bridge process over Zenoh, pymodbus / python-can / pyserial against the
byte-level fakes of the gripper and both taxel arrays; the world follows the driven robots.
A short scene: one clutter object, two views and two touches."""

import json

from controller.cycle import run_cycle
from controller.supervisor import State
from tests.controller.protocol_support import short_protocol_cycle


def test_a_cycle_through_the_real_client_stacks_completes_and_reports(tmp_path):
    config, job = short_protocol_cycle(clutter=1)  # declutter decides, but the grasps are covered elsewhere
    outcome = run_cycle(config, job, runs_dir=tmp_path, interactive=False)
    assert outcome.state is State.COMPLETE, outcome.reason
    report = json.loads((outcome.run_dir / "report.json").read_text())
    assert [r["phase"] for r in report["results"]] == ["declutter", "explore", "reconstruct", "estimate"]
    explore = report["results"][1]
    assert explore["points"] > 0 and explore["views"] + explore["touches"] >= 2
    assert 0.0 < report["ground_truth"]["adi_m"] < 0.1
    logs = outcome.run_dir / "logs"
    assert (logs / "panda_bridge.log").exists()  # the bridge ran as the cell's own child process
