"""The ``cell train reconstruction`` job: simulated category shapes -> a shipped checkpoint.

Wires the data generator (sim_fakes) to the training loop (perception) and
writes, beside the checkpoint ``OUT``: ``OUT.csv`` (one line per epoch: loss,
validation Chamfer, seconds) and ``OUT.png`` (the loss plot). The CSV and the
checkpoint are rewritten after every epoch, so an interrupted run keeps its
last finished epoch.
"""

import csv
import platform
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

from core.errors import ConfigError


@dataclass(frozen=True)
class TrainingRun:
    """What a training job produced."""

    checkpoint: Path
    log_csv: Path
    plot_png: Path
    val_cd_cm: float
    seconds: float


def parse_categories(text: str) -> tuple[str, ...]:
    """``all`` or a comma-separated list of known categories."""
    from sim_fakes.world import CATEGORIES

    if text == "all":
        return CATEGORIES
    cats = tuple(c.strip() for c in text.split(",") if c.strip())
    unknown = [c for c in cats if c not in CATEGORIES]
    if unknown or not cats:
        raise ConfigError(f"--category {text!r}: unknown {unknown or 'empty'}; use 'all' or a comma "
                          f"list of {', '.join(CATEGORIES)}")
    return cats


def run_training(categories, out: Path, *, epochs: int, seed: int, steps_per_epoch: int,
                 batch_size: int, pool_size: int, threads: int, progress: bool = True,
                 command: str = "") -> TrainingRun:
    import torch

    from perception.reconstruction import checkpoint
    from perception.reconstruction.network import NetConfig
    from perception.reconstruction.train import TrainConfig, train
    from sim_fakes.reconstruction import TrainingStream, validation_batches
    from sim_fakes.reconstruction import DATA_VERSION

    if epochs < 1 or steps_per_epoch < 1 or batch_size < 2 or pool_size < 1 or threads < 1:
        raise ConfigError(f"training sizes must be positive (epochs={epochs}, steps={steps_per_epoch}, "
                          f"batch={batch_size} >= 2 for batch norm, pool={pool_size}, threads={threads})")
    torch.set_num_threads(threads)
    t0 = time.perf_counter()
    net_cfg = NetConfig(tuple(categories))
    cfg = TrainConfig(epochs=epochs, steps_per_epoch=steps_per_epoch, batch_size=batch_size, seed=seed)
    stream = TrainingStream(categories, seed, pool_size=pool_size, refresh=max(1, pool_size // 4),
                            batch_size=batch_size, input_points=net_cfg.input_points)
    val = validation_batches(categories, seed, input_points=net_cfg.input_points)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    log_csv, plot_png = out.with_suffix(".csv"), out.with_suffix(".png")
    history = []
    bar = _progress(epochs * steps_per_epoch, progress)
    meta = {"seed": seed, "data_version": DATA_VERSION, "train": asdict(cfg), "pool_size": pool_size,
            "threads": threads, "torch": str(torch.__version__), "machine": platform.node() or "unknown",
            "command": command}

    def on_step(step, loss):
        bar.update(1)
        bar.set_postfix(loss=f"{loss:.4f}", refresh=False)

    def on_epoch_end(record):
        history.append(record)
        bar.write(f"epoch {record.epoch}: loss {record.train_loss:.4f}  val CD {record.val_cd_cm:.3f} cm  "
                  f"({record.seconds:.0f} s)")
        _write_csv(log_csv, history)
        checkpoint.save(out, net, {**meta, "epochs_done": record.epoch, "val_cd_cm": record.val_cd_cm,
                                   "history": [asdict(h) for h in history],
                                   "seconds": time.perf_counter() - t0})

    from perception.reconstruction.network import CompletionNet

    torch.manual_seed(seed)
    net = CompletionNet(net_cfg)
    train(net_cfg, cfg, stream, val, on_step=on_step, on_epoch_start=stream.new_epoch,
          on_epoch_end=on_epoch_end, model=net)
    bar.close()
    _plot(plot_png, history, categories)
    seconds = time.perf_counter() - t0
    checkpoint.save(out, net, {**meta, "epochs_done": epochs, "val_cd_cm": history[-1].val_cd_cm,
                               "history": [asdict(h) for h in history], "seconds": seconds})
    return TrainingRun(out, log_csv, plot_png, history[-1].val_cd_cm, seconds)


def _progress(total: int, enabled: bool):
    from tqdm import tqdm

    return tqdm(total=total, unit="step", disable=not enabled, file=sys.stderr, dynamic_ncols=True)


def _write_csv(path: Path, history) -> None:
    tmp = path.with_name(path.name + ".tmp")
    with tmp.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["epoch", "train_loss", "val_cd", "val_cd_cm", "seconds", "lr"])
        for h in history:
            w.writerow([h.epoch, f"{h.train_loss:.6f}", f"{h.val_cd:.6f}", f"{h.val_cd_cm:.4f}",
                        f"{h.seconds:.1f}", f"{h.lr:.2e}"])
    tmp.replace(path)


def _plot(path: Path, history, categories) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    epochs = [h.epoch for h in history]
    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.plot(epochs, [h.train_loss for h in history], "o-", label="train loss (CD dense + 0.5 coarse)")
    ax.plot(epochs, [h.val_cd for h in history], "s-", label="validation CD (dense)")
    ax.set_xlabel("epoch")
    ax.set_ylabel("Chamfer, normalised units")
    ax2 = ax.twinx()
    ax2.plot(epochs, [h.val_cd_cm for h in history], "s--", color="tab:green", alpha=0.5)
    ax2.set_ylabel("validation CD (cm)", color="tab:green")
    ax.set_title(f"reconstruction training: {', '.join(categories)}"[:70], fontsize=9)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
