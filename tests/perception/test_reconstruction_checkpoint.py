"""Checkpoints: refused on a mismatch; the shipped one reconstructs held-out instances."""

import numpy as np
import pytest
import torch

from core.errors import ConfigError, PerceptionError
from core.transforms import apply
from perception.metrics import chamfer_directions
from perception.reconstruction import checkpoint, reconstruct
from perception.reconstruction.network import CompletionNet, NetConfig
from sim_fakes.reconstruction import data as rd

TINY = NetConfig(categories=("cup",), input_points=32, coarse_points=16, fold=4, fold_hidden=16)
# Stated bounds for the shipped checkpoint on one held-out instance per category
# (split "test", never trained on): the targets, CD < 1.0 cm with views and
# touches and < 1.5 cm from touches only (the benchmark's per-category means are
# 0.22-0.66 cm). The reconstruction must beat the raw input's CD, by 30 % from
# touches only; with 3 views the input is already fairly complete (README: 34 % on
# the benchmark mean, below 40 % for some categories), so there only "better than it".
BOUND_CM = {"visuo_tactile": 1.0, "touch_only": 1.5}
VS_INPUT = {"visuo_tactile": 1.0, "touch_only": 0.7}


@pytest.fixture(autouse=True)
def _one_thread():
    torch.set_num_threads(1)


@pytest.fixture
def tiny_checkpoint(tmp_path):
    torch.manual_seed(0)
    return checkpoint.save(tmp_path / "tiny.pt", CompletionNet(TINY), {"seed": 0}), tmp_path


def _tamper(path, edit):
    payload = torch.load(path, weights_only=True)
    edit(payload)
    torch.save(payload, path)


def test_round_trip_keeps_config_meta_and_outputs(tiny_checkpoint):
    path, _ = tiny_checkpoint
    net, meta = checkpoint.load(path)
    assert net.cfg == TINY and meta == {"seed": 0}
    x = torch.randn(1, 32, 3)
    again, _ = checkpoint.load(path)
    with torch.no_grad():
        assert torch.equal(net(x, torch.tensor([0]))[1], again(x, torch.tensor([0]))[1])


@pytest.mark.parametrize("edit, message", [
    (lambda p: p["config"].update(arch="pointnet-v0"), "config.arch='pointnet-v0'"),
    (lambda p: p["config"].update(coarse_points=64), "has shape"),
    (lambda p: p["config"].pop("fold"), "missing \\['fold'\\]"),
    (lambda p: p["config"].update(dropout=0.1), "unknown \\['dropout'\\]"),
    (lambda p: p.update(normalisation="bbox-v0"), "normalisation='bbox-v0'"),
    (lambda p: p.update(format=99), "format=99"),
    (lambda p: p["state_dict"].pop("embedding.weight"), "'embedding.weight' is missing"),
])
def test_a_mismatched_checkpoint_is_refused_naming_the_field_and_the_fix(tiny_checkpoint, edit, message):
    path, _ = tiny_checkpoint
    _tamper(path, edit)
    with pytest.raises(ConfigError, match=message) as err:
        checkpoint.load(path)
    assert "cell train reconstruction" in str(err.value)


def test_a_missing_checkpoint_says_how_to_get_one(tmp_path):
    with pytest.raises(ConfigError, match="does not exist.*cell train reconstruction"):
        checkpoint.load(tmp_path / "none.pt")


def test_reconstruct_refuses_an_unknown_category_and_too_few_points(tiny_checkpoint):
    path, _ = tiny_checkpoint
    pts = np.random.default_rng(0).normal(size=(50, 3)) * 0.05
    with pytest.raises(PerceptionError, match="category='mug'"):
        reconstruct(pts, "mug", checkpoint=path)
    with pytest.raises(PerceptionError, match="at least 16"):
        reconstruct(pts[:5], "cup", checkpoint=path)


def test_shipped_checkpoint_matches_the_data_generator():
    _, meta = checkpoint.load()
    assert meta["data_version"] == rd.DATA_VERSION
    assert set(checkpoint.load()[0].cfg.categories) == set(rd.CATEGORIES)


@pytest.mark.parametrize("category", rd.CATEGORIES)
def test_shipped_checkpoint_reconstructs_a_held_out_instance(category):
    inst, truth = rd.make_instance_and_truth(0, "test", category, 0, truth_points=4096)
    for mode, budget in (("visuo_tactile", rd.VISUO_TACTILE), ("touch_only", rd.TOUCH_ONLY)):
        obs = rd.sample(inst, budget, np.random.default_rng(11), truth_points=16)
        truth_world = apply(obs.T_world_object, truth)
        rec = reconstruct(obs.input_world, category)
        assert rec.points_world.shape == (2048, 3)
        cd = np.mean(chamfer_directions(rec.points_world, truth_world)) * 100
        cd_input = np.mean(chamfer_directions(obs.input_world, truth_world)) * 100
        assert cd < BOUND_CM[mode], (mode, cd)
        assert cd < VS_INPUT[mode] * cd_input, (mode, cd, cd_input)
        again = reconstruct(obs.input_world, category)
        np.testing.assert_array_equal(again.points, rec.points)  # deterministic
