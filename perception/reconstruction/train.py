"""The training loop: any batch source in, a trained network and its loss history out.

The loop knows nothing of where batches come from (the simulated shapes live in
sim_fakes, which perception must not import): the caller passes
``next_batch(step) -> Batch``, fixed validation batches, and optional hooks for
a progress bar and for refreshing its data at each epoch.
"""

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, eq=False)
class Batch:
    """Normalised training pairs (canonical frame, ``canonical.py``).

    ``inputs`` (B,N,3) and ``targets`` (B,M,3) float32 in normalised units,
    ``category`` (B,) int64 indices into the network's categories, ``scale``
    (B,) m per normalised unit (turns a normalised Chamfer distance into metres).
    """

    inputs: np.ndarray
    targets: np.ndarray
    category: np.ndarray
    scale: np.ndarray


@dataclass(frozen=True)
class TrainConfig:
    epochs: int = 12
    steps_per_epoch: int = 250
    batch_size: int = 16
    lr: float = 1e-3
    lr_final: float = 2e-5     # cosine decay to this
    coarse_weight: float = 0.5  # the coarse cloud's Chamfer term (places the parts early)
    seed: int = 0


@dataclass(frozen=True)
class EpochRecord:
    """One line of the loss log: mean training loss (normalised units) and validation CD."""

    epoch: int
    train_loss: float
    val_cd: float      # mean-of-directions Chamfer, normalised units
    val_cd_cm: float   # the same in cm (times each sample's scale)
    seconds: float
    lr: float


def train(net_cfg, cfg: TrainConfig, next_batch: Callable[[int], Batch], val: Sequence[Batch], *,
          on_step: Callable[[int, float], None] | None = None,
          on_epoch_start: Callable[[int], None] | None = None,
          on_epoch_end: Callable[[EpochRecord], None] | None = None, model=None):
    """Train a ``CompletionNet`` (new from ``net_cfg`` unless ``model`` is given).

    Returns ``(model, history)`` with one :class:`EpochRecord` per epoch.
    Deterministic for a fixed ``cfg.seed`` and batch source (CPU, fixed threads).
    """
    import torch

    from perception.reconstruction.network import CompletionNet

    torch.manual_seed(cfg.seed)
    net = model if model is not None else CompletionNet(net_cfg)
    opt = torch.optim.Adam(net.parameters(), lr=cfg.lr)
    total = cfg.epochs * cfg.steps_per_epoch
    history: list[EpochRecord] = []
    step = 0
    for epoch in range(cfg.epochs):
        if on_epoch_start is not None:
            on_epoch_start(epoch)
        t0, losses = time.perf_counter(), []
        net.train()
        for _ in range(cfg.steps_per_epoch):
            lr = _cosine(cfg, step, total)
            for group in opt.param_groups:
                group["lr"] = lr
            loss = _loss(net, next_batch(step), cfg.coarse_weight)
            opt.zero_grad()
            loss.backward()
            opt.step()
            losses.append(float(loss.detach()))
            step += 1
            if on_step is not None:
                on_step(step, losses[-1])
        val_cd, val_cm = evaluate(net, val)
        record = EpochRecord(epoch + 1, float(np.mean(losses)), val_cd, val_cm,
                             time.perf_counter() - t0, lr)
        history.append(record)
        if on_epoch_end is not None:
            on_epoch_end(record)
    net.eval()
    return net, history


def evaluate(net, batches: Sequence[Batch]) -> tuple[float, float]:
    """Mean dense Chamfer over ``batches``: (normalised units, cm)."""
    import torch

    from perception.reconstruction.chamfer import chamfer

    if not batches:
        return math.nan, math.nan
    net.eval()
    norm, cm = [], []
    with torch.no_grad():
        for b in batches:
            _, dense = net(torch.from_numpy(b.inputs), torch.from_numpy(b.category))
            cd = chamfer(dense, torch.from_numpy(b.targets)).numpy()
            norm.append(cd)
            cm.append(cd * b.scale * 100.0)
    return float(np.concatenate(norm).mean()), float(np.concatenate(cm).mean())


def _loss(net, batch: Batch, coarse_weight: float):
    import torch

    from perception.reconstruction.chamfer import chamfer

    target = torch.from_numpy(batch.targets)
    coarse, dense = net(torch.from_numpy(batch.inputs), torch.from_numpy(batch.category))
    return (chamfer(dense, target) + coarse_weight * chamfer(coarse, target)).mean()


def _cosine(cfg: TrainConfig, step: int, total: int) -> float:
    t = step / max(total - 1, 1)
    return cfg.lr_final + 0.5 * (cfg.lr - cfg.lr_final) * (1 + math.cos(math.pi * t))
