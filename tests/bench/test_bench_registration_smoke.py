"""Quick run of the registration benchmark: 2 models, 1 trial, 20 points."""

import json

import numpy as np
import pytest

import bench.registration as bench


@pytest.fixture
def two_models(tmp_path):
    source = bench.default_models_dir()
    meshes = sorted(p for p in source.glob("*") if p.suffix.lower() in bench.MESH_SUFFIXES)[:2] \
        if source.is_dir() else []
    if len(meshes) < 2:
        pytest.skip(f"Stanford meshes not found in {source}")
    folder = tmp_path / "models"
    folder.mkdir()
    for mesh in meshes:
        (folder / mesh.name).symlink_to(mesh)
    return folder


def test_benchmark_smoke(tmp_path, two_models, capsys):
    out = tmp_path / "bench.json"
    code = bench.main(["--json", str(out), "--models", str(two_models), "--points", "20",
                       "--trials", "1", "--methods", "stiqf,icp", "--variants", "partial",
                       "--variant-trials", "1", "--all-cores"])
    assert code == 0
    report = json.loads(out.read_text())
    assert set(report["summary"]) == {"stiqf", "icp"}
    cell = report["summary"]["stiqf"]["20"]
    assert set(cell) == {"add_mean", "adi_mean", "rot_err_deg_median", "success_rate",
                         "time_median_s"}
    assert 0.0 <= cell["success_rate"] <= 1.0 and cell["adi_mean"] <= cell["add_mean"] + 1e-12
    assert set(report["summary_variants"]["partial"]["icp"]["20"]) == set(cell)
    rows = [r for r in report["rows"] if r["variant"] == "main"]
    assert len(rows) == 2 * 2  # 2 models x 2 methods x 1 trial
    assert {"add", "adi", "rot_err_deg", "trans_err", "success", "time_s"} <= set(rows[0])
    assert out.with_suffix(".png").stat().st_size > 1000
    assert "| stiqf | 20 |" in capsys.readouterr().out


def test_ambiguity_and_ablation_smoke(tmp_path, two_models, capsys):
    out = tmp_path / "extras.json"
    code = bench.main(["--json", str(out), "--models", str(two_models), "--skip-main",
                       "--variants", "none", "--ambiguity", "--ambiguity-trials", "1",
                       "--ambiguity-cases", "full_40,sparse_5", "--ablation",
                       "--ablation-trials", "1", "--ablation-points", "20", "--seed", "3",
                       "--all-cores"])
    assert code == 0
    report = json.loads(out.read_text())
    amb = report["summary"]["ambiguity"]
    assert set(amb) >= {"wrong_unflagged_rate", "correct_flagged_rate", "cases"}
    assert set(amb["cases"]) == {"full_40", "sparse_5"}
    assert sum(amb["table"].values()) == len(report["ambiguity_rows"]) == 2 * 2
    assert all(r["flagged"] for r in report["ambiguity_rows"] if r["case"] == "sparse_5")
    abl = report["summary"]["ablation"]
    assert set(abl) == {"stiqf_paper", "stiqf", "stiqf_svd", "stiqf_paper_svd", "sa_icp",
                        "sa_sicp"}
    assert abl["stiqf"]["20"]["trials"] == 2
    assert "| stiqf_paper | 20 |" in capsys.readouterr().out


def test_same_pose_for_every_method(two_models):
    """Trials depend on the seed only, never on the method that runs them."""
    models = bench.load_models(two_models)
    mesh = next(iter(models.values()))
    seed = bench._trial_seed(0, "main", 0, 20, 0)

    a = bench.make_trial(mesh, 20, bench.Scenario("main"), np.random.default_rng(seed))
    b = bench.make_trial(mesh, 20, bench.Scenario("main"), np.random.default_rng(seed))
    np.testing.assert_array_equal(a.T_true, b.T_true)
    np.testing.assert_array_equal(a.scene, b.scene)


def test_default_models_dir_honours_the_environment(monkeypatch, tmp_path):
    monkeypatch.setenv("CELL_SHARED_DATA", str(tmp_path))
    assert bench.default_models_dir() == tmp_path / "stanford"
    monkeypatch.delenv("CELL_SHARED_DATA")
    assert bench.default_models_dir().parts[-3:] == ("shared", "data", "stanford")
