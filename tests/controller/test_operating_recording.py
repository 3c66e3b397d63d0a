"""run.rrd from a run directory: a cycle whose phases write clouds, images, arrays and poses, and
actions and robot poses in the event stream; rerun's own reader (rerun.chunk.RrdReader) opens the
file and finds every expected entity, the growing cloud at each of its steps."""

from collections import Counter

import cv2
import numpy as np
import pytest

from controller.operating import write_recording
from controller.snapshot_files import write_cloud
from controller.supervisor import Command, RunRecord, State, Supervisor
from tests.controller.supervisor_support import ScriptedDevices


class WritingPhase:
    """Writes what the real phases write, by the run directory's conventions, and emits actions."""

    def __init__(self, name, write):
        self.name, self._write = name, write

    def enter(self, ctx):
        pass

    def exit(self, ctx):
        pass

    def run(self, ctx):
        d = ctx.record.phase_dir(self.name)
        d.mkdir(parents=True, exist_ok=True)
        self._write(ctx, d)
        return {}


def _declutter(ctx, d):
    rng = np.random.default_rng(0)
    colour = rng.integers(0, 255, (48, 64, 3), dtype=np.uint8)
    cv2.imwrite(str(d / "topview_000.png"), colour)
    cv2.imwrite(str(d / "depth_000.png"), rng.integers(400, 900, (48, 64)).astype(np.uint16))
    cv2.imwrite(str(d / "instance_mask.png"), rng.integers(0, 4, (48, 64)).astype(np.uint8))
    ctx.action("push", object="mug", target=[0.1, 0.2, 0.05], T_world_ur5_tool0=np.eye(4).tolist())
    ctx.action("grasp", object="box", target=[0.0, -0.1, 0.04])


def _explore(ctx, d):
    rng = np.random.default_rng(1)
    for step in range(3):  # the target's cloud grows by one view at a time
        write_cloud(d / f"target_cloud_{step:03d}.ply", rng.normal(size=(20 * (step + 1), 3)) * 0.02)
        pose = np.eye(4)
        pose[:3, 3] = [0.3, 0.0, 0.4 + 0.01 * step]
        ctx.action("view", T_world_camera=pose.tolist())
    ctx.record.write_array("explore", "occupied.npy", rng.uniform(-0.1, 0.1, (50, 3)))
    ctx.record.write_array("explore", "contacts.npy", rng.uniform(-0.05, 0.05, (7, 3)))


def _estimate(ctx, d):
    rng = np.random.default_rng(2)
    write_cloud(d / "model.ply", rng.normal(size=(100, 3)) * 0.03)
    ctx.record.write_json("estimate", "pose.json", {"T_world_object": np.eye(4).tolist(), "scale": [1, 1, 1],
                                                    "ground_truth": {"T_world_object": np.eye(4).tolist()}})
    np.savez(d / "trajectory.npz", T_world_panda=np.stack([np.eye(4)] * 4), residuals=np.ones(5))


@pytest.fixture
def finished_run(tmp_path):
    record = RunRecord.create(tmp_path, config_yaml="name: t\n", label="rec")
    phases = [WritingPhase("declutter", _declutter), WritingPhase("explore", _explore),
              WritingPhase("estimate", _estimate)]
    sup = Supervisor(phases, ScriptedDevices(), record, watch_period_s=0.01)
    sup.post_nowait(Command.START, source="test")
    assert sup.run(timeout_s=20) is State.COMPLETE
    record.close()
    return record.path


def _rows_by_entity(path):
    from rerun.chunk import RrdReader

    rows = Counter()
    for chunk in RrdReader(str(path)).store().stream():
        rows[chunk.entity_path] += chunk.num_rows
    return rows


def test_the_recording_opens_with_rerun_and_holds_the_expected_entities(finished_run):
    path = write_recording(finished_run)
    assert path == finished_run / "run.rrd" and not list(finished_run.glob(".*.tmp"))
    rows = _rows_by_entity(path)
    expected = {"/cell/state": 4, "/cell/phase": 9, "/cell/commands": 1, "/cell/actions/declutter": 2,
                "/cell/actions/explore": 3, "/world/actions/declutter": 2, "/world/poses/T_world_ur5_tool0": 1,
                "/world/poses/T_world_camera": 3, "/images/declutter/topview": 1, "/images/declutter/depth": 1,
                "/images/declutter/instance_mask": 1, "/world/phases/explore/target_cloud": 3,
                "/world/phases/explore/occupied": 1, "/world/phases/explore/contacts": 1,
                "/world/phases/estimate/model": 1, "/world/phases/estimate/pose/T_world_object": 1,
                "/world/phases/estimate/pose/ground_truth/T_world_object": 1,
                "/world/phases/estimate/trajectory/T_world_panda": 4, "/arrays/estimate/trajectory/residuals": 1,
                "/files/estimate/pose": 1}
    assert {e: rows.get(e, 0) for e in expected} == expected


def test_the_cloud_keeps_its_steps_and_rerun_verifies_the_file(finished_run):
    import subprocess
    import sys
    from pathlib import Path

    from rerun.chunk import RrdReader

    path = write_recording(finished_run)
    sizes = []
    for chunk in RrdReader(str(path)).store().stream():
        if chunk.entity_path == "/world/phases/explore/target_cloud":
            assert "step" in chunk.timeline_names
            batch = chunk.to_record_batch()
            column = [c for c in batch.schema.names if c.endswith("Points3D:positions")][0]
            sizes += [len(v) for v in batch.column(column).to_pylist()]
    assert sizes == [20, 40, 60]
    rerun = Path(sys.executable).with_name("rerun")
    done = subprocess.run([str(rerun), "rrd", "verify", str(path)], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
