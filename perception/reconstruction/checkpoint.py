"""Checkpoints: the weights with the config, seed, data version and score that made them.

A checkpoint is refused (``ConfigError``) unless its architecture, its network
config and its normalisation scheme match this code exactly, and its weights
have exactly the parameter names and shapes the config builds: a silently
mismatched network would reconstruct garbage.
"""

from dataclasses import fields
from pathlib import Path

from core.errors import ConfigError
from perception.reconstruction import canonical

FORMAT = 1
SHIPPED_DIR = Path(__file__).parent / "checkpoints"
SHIPPED = SHIPPED_DIR / "all_categories.pt"  # one network for every category


def save(path, net, meta: dict) -> Path:
    """Write ``net`` (a CompletionNet) with ``meta`` (seed, data_version, val_cd_cm, ...)."""
    import torch

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    payload = {"format": FORMAT, "config": net.cfg.to_dict(), "normalisation": canonical.SCHEME,
               "meta": dict(meta), "state_dict": _half(net.state_dict())}
    tmp = path.with_name(path.name + ".tmp")
    torch.save(payload, tmp)
    tmp.replace(path)  # atomic: a crash never leaves half a checkpoint behind
    return path


def _half(state: dict) -> dict:
    """Float weights stored as float16: half the file (~3 MB). Measured on the shipped
    checkpoint: validation CD 0.457292 cm with float32 weights, 0.457298 with float16."""
    return {k: v.half() if v.is_floating_point() else v for k, v in state.items()}


def load(path=None):
    """(CompletionNet in eval mode, meta dict) from ``path`` (default: the shipped one)."""
    import torch

    from perception.reconstruction.network import ARCH, CompletionNet, NetConfig

    path = Path(path) if path is not None else SHIPPED
    if not path.is_file():
        raise ConfigError(f"reconstruction checkpoint {path} does not exist; train one with "
                          "`cell train reconstruction --out FILE` or use the shipped "
                          f"{SHIPPED}")
    # weights_only: a checkpoint is data, never code. TorchVersion (a str) is allowed
    # because the first shipped checkpoint's meta recorded torch.__version__ as is.
    with torch.serialization.safe_globals([torch.torch_version.TorchVersion]):
        payload = torch.load(path, map_location="cpu", weights_only=True)
    fix = f"; retrain it with `cell train reconstruction --out {path}` (see {SHIPPED_DIR / 'TRAINED.md'})"
    if payload.get("format") != FORMAT:
        raise ConfigError(f"checkpoint {path}: format={payload.get('format')!r}, this code reads "
                          f"format {FORMAT}{fix}")
    if payload.get("normalisation") != canonical.SCHEME:
        raise ConfigError(f"checkpoint {path}: normalisation={payload.get('normalisation')!r}, this code "
                          f"normalises with {canonical.SCHEME!r}{fix}")
    cfg = _config(payload.get("config", {}), path, fix, NetConfig, ARCH)
    net = CompletionNet(cfg)
    _check_weights(net.state_dict(), payload["state_dict"], path, fix)
    net.load_state_dict(payload["state_dict"])  # copy_ casts float16 back to float32
    net.eval()
    return net, payload.get("meta", {})


def _config(saved: dict, path, fix: str, NetConfig, ARCH):
    names = {f.name for f in fields(NetConfig)}
    unknown, missing = set(saved) - names, names - set(saved)
    if unknown or missing:
        raise ConfigError(f"checkpoint {path}: config fields differ from the code "
                          f"(unknown {sorted(unknown)}, missing {sorted(missing)}){fix}")
    if saved["arch"] != ARCH:
        raise ConfigError(f"checkpoint {path}: config.arch={saved['arch']!r}, this code builds "
                          f"{ARCH!r}{fix}")
    return NetConfig(**{**saved, "categories": tuple(saved["categories"])})


def _check_weights(expected: dict, saved: dict, path, fix: str) -> None:
    for name, tensor in expected.items():
        if name not in saved:
            raise ConfigError(f"checkpoint {path}: weight {name!r} is missing{fix}")
        if tuple(saved[name].shape) != tuple(tensor.shape):
            raise ConfigError(f"checkpoint {path}: weight {name!r} has shape {tuple(saved[name].shape)}, "
                              f"the config builds {tuple(tensor.shape)}{fix}")
    extra = sorted(set(saved) - set(expected))
    if extra:
        raise ConfigError(f"checkpoint {path}: unexpected weights {extra[:3]}{fix}")
