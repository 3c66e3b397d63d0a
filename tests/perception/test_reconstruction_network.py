"""The completion network, its Chamfer loss and its training loop (tiny sizes, seconds)."""

import numpy as np
import pytest
import torch

from perception.reconstruction.chamfer import chamfer, directional
from perception.reconstruction.network import CompletionNet, NetConfig
from perception.reconstruction.train import Batch, TrainConfig, evaluate, train

TINY = NetConfig(categories=("cup", "mug"), input_points=64, coarse_points=32, fold=4, fold_hidden=32)


@pytest.fixture(autouse=True)
def _one_thread():
    torch.set_num_threads(1)


def test_forward_shapes():
    net = CompletionNet(TINY)
    coarse, dense = net(torch.randn(3, 64, 3), torch.tensor([0, 1, 0]))
    assert coarse.shape == (3, 32, 3)
    assert dense.shape == (3, TINY.dense_points, 3) == (3, 128, 3)


def test_default_config_gives_2048_points_from_any_input_size():
    cfg = NetConfig(categories=("cup",))
    net = CompletionNet(cfg).eval()
    with torch.no_grad():
        _, dense = net(torch.randn(1, 100, 3), torch.tensor([0]))  # PointNet takes any N
    assert dense.shape == (1, 2048, 3)


def test_encoder_is_invariant_to_the_order_of_the_points():
    torch.manual_seed(0)
    net = CompletionNet(TINY).eval()
    with torch.no_grad():
        net.encoder.attention.gamma.fill_(0.7)  # attention active, not the identity it starts as
        x = torch.randn(2, 64, 3)
        perm = torch.randperm(64)
        a, b = net.encoder(x), net.encoder(x[:, perm])
    assert torch.allclose(a, b, atol=1e-5)
    assert not torch.allclose(net.encoder(x), net.encoder(x * 1.1), atol=1e-3)  # not constant


def test_chamfer_is_the_mean_of_both_directions_of_plain_distances():
    a, b = torch.randn(2, 50, 3), torch.randn(2, 70, 3)
    d = torch.cdist(a, b)
    expected = 0.5 * (d.min(2).values.mean(1) + d.min(1).values.mean(1))
    assert torch.allclose(chamfer(a, b), expected, atol=1e-4)
    ab, _ = directional(a, b)
    assert torch.allclose(ab, d.min(2).values.mean(1), atol=1e-4)
    assert chamfer(a, a).max() < 1e-3  # only the sqrt's epsilon remains


def test_chamfer_gradient_pulls_points_onto_the_target():
    a = torch.zeros(1, 4, 3, requires_grad=True)
    b = torch.tensor([[[1.0, 0, 0]]])
    chamfer(a, b).sum().backward()
    assert (a.grad[..., 0] < 0).all()  # descending moves every point toward +x


def _tiny_batches():
    rng = np.random.default_rng(0)
    out = []
    for _ in range(2):  # two fixed batches: a squashed sphere per category
        cat = rng.integers(0, 2, 4)
        dirs = rng.normal(size=(4, 256, 3))
        dirs /= np.linalg.norm(dirs, axis=2, keepdims=True)
        shape = dirs * np.where(cat[:, None, None] == 0, [1.0, 1.0, 0.5], [0.6, 1.2, 1.0])
        seen = np.where(shape[:, :, :1] > 0, shape, shape * [-1, 1, 1])[:, :64]  # one side
        out.append(Batch(seen.astype(np.float32), shape.astype(np.float32), cat.astype(np.int64),
                         np.full(4, 0.05)))
    return out


def test_a_short_training_run_lowers_the_loss():
    batches = _tiny_batches()
    torch.manual_seed(0)
    before = evaluate(CompletionNet(TINY), batches)[0]
    net, history = train(TINY, TrainConfig(epochs=2, steps_per_epoch=30, batch_size=4, lr=3e-3),
                         lambda step: batches[step % 2], batches)
    after = evaluate(net, batches)[0]
    assert len(history) == 2 and history[-1].val_cd == pytest.approx(after, rel=1e-5)
    assert after < 0.6 * before, (before, after)
    assert history[-1].train_loss < history[0].train_loss
    assert history[-1].val_cd_cm == pytest.approx(after * 5.0, rel=1e-5)  # scale 0.05 m -> cm
