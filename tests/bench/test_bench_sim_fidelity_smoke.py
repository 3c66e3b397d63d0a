"""``cell bench sim-fidelity --quick`` runs end to end and reports every figure beside its reference."""

import json

from controller.cli import main


def test_bench_sim_fidelity_writes_every_figure(tmp_path, capsys):
    out = tmp_path / "fidelity.json"
    assert main(["bench", "sim-fidelity", "--quick", "--seed", "5", "--json", str(out)]) == 0
    result = json.loads(out.read_text())
    assert json.loads(capsys.readouterr().out) == result
    assert {"depth", "depth_edges", "taxels", "stops", "snapshot", "oracle_uses", "details"} <= set(result)
    assert all(r["random_error_mm"] > 0 and "reference_systematic_mm" in r for r in result["depth"])
    assert result["depth_edges"]["filter_off"]["flying_fraction"] > 0
    assert result["taxels"]["xela"]["curve"][-1]["max_taxel_force_n"] <= 3.0
    assert result["stops"]["ur5"]["stopped"] and result["stops"]["panda"]["stopped"]
    assert result["oracle_uses"] == 0 and result["snapshot"]["rows"][0]["planner"] == "segmented"
