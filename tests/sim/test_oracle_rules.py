"""No ground truth in planning: outside sim_fakes/, bench/ and tests/ nothing names the oracle,
and the snapshot job reads the world only through SceneTruth."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PRODUCTION = ("controller", "perception", "planning", "calibration", "drivers", "config", "core")


def _sources(*dirs):
    for d in dirs:
        yield from (ROOT / d).rglob("*.py") if (ROOT / d).exists() else ()


def test_production_code_never_names_the_oracle():
    offenders = [str(p.relative_to(ROOT)) for p in _sources(*PRODUCTION) if "OracleTarget" in p.read_text()]
    assert offenders == []


def test_the_snapshot_plans_without_world_or_truth_access():
    text = (ROOT / "controller" / "snapshot.py").read_text()
    assert not re.search(r"(?<!sim_fakes)\.world\b|\.truth\b|signed_distance|world_bounds", text)
