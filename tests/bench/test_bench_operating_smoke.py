"""One quick run of ``cell bench operating`` (the figures live in the README, not here)."""

import json

from bench import operating


def test_bench_operating_runs_and_reports_each_command(tmp_path, capsys):
    assert operating.main(["--trials", "2", "--seed", "3", "--runs-dir", str(tmp_path)]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["hold"]["n"] == 2 and result["resume"]["n"] == 2 and result["abort"]["n"] == 1
    assert result["all"]["accepted"] == 5 and result["all"]["act_max_ms"] > 0 and "load_avg_1m" in result
