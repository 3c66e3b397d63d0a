"""`cell explore --sim` end to end: one view and one touch on the simulated cell."""

import json

import numpy as np
import open3d as o3d
import pytest

from controller.cli import main
from core.errors import ConfigError


@pytest.fixture(scope="module")
def explore_dir(tmp_path_factory):
    # Seed 0: an opaque target. Seed 2's is glass, where the region-weighted view gain is worth
    # nothing (as it should be): active then touches only.
    out = tmp_path_factory.mktemp("explore") / "seed0"
    assert main(["explore", "--sim", "--seed", "0", "--budget", "1,1", "--out", str(out)]) == 0
    return out


def test_writes_cloud_grid_and_one_picture_per_step(explore_dir):
    record = json.loads((explore_dir / "exploration.json").read_text())
    assert sorted(s["kind"] for s in record["steps"]) == ["touch", "view"]  # the budget allows one of each
    for k in range(1, len(record["steps"]) + 1):
        assert (explore_dir / f"step_{k:02d}.png").stat().st_size > 1000
    grid = np.load(explore_dir / "grid.npz")
    assert grid["log_odds"].ndim == 3 and grid["entropy_bits"].shape == grid["log_odds"].shape
    assert record["oracle_used"]


def test_cloud_has_labelled_points_on_the_target(explore_dir):
    cloud = o3d.io.read_point_cloud(str(explore_dir / "cloud.ply"))
    header = (explore_dir / "cloud.ply").read_text().split("end_header")[0]
    assert "property uchar source" in header and "property int step" in header
    assert len(cloud.points) > 0


def test_bad_budget_is_refused_by_name():
    from controller.commands.explore import parse_budget
    with pytest.raises(ConfigError, match="--budget"):
        parse_budget("three")
