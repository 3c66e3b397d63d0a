"""The ``cell`` command: one entry point for operators, technicians and CI.

Library code raises ``CellError``s; only this module turns them into messages
and exit codes (1 for a cell error, 2 for a usage error).
"""

import argparse
import importlib
import pkgutil
import sys
from pathlib import Path

from controller import commands
from core.errors import CellError


def _cmd_config_validate(args) -> int:
    from config.loader import load_config

    load_config(args.file)
    print("ok")
    return 0


def _cmd_sim_snapshot(args) -> int:
    from controller.snapshot import run_snapshot

    replay = getattr(args, "camera_replay", None)
    report = run_snapshot(config_path=args.config, seed=args.seed, out_dir=Path(args.out),
                          camera_replay=Path(replay) if replay else None)
    print(report.summary())
    return 0


def bench_names() -> list[str]:
    import bench

    return sorted(m.name for m in pkgutil.iter_modules(bench.__path__) if not m.name.startswith("_"))


def _cmd_bench(args) -> int:
    names = bench_names()
    name = args.name.replace("-", "_")  # `cell bench sim-fidelity` runs bench/sim_fidelity.py
    if name not in names:
        print(f"unknown benchmark {args.name!r}; available: {', '.join(names) or 'none'}", file=sys.stderr)
        return 2
    module = importlib.import_module(f"bench.{name}")
    return int(module.main(args.args) or 0)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="cell", description="Visuo-tactile cell supervisor")
    sub = parser.add_subparsers(dest="command", required=True)

    cfg = sub.add_parser("config", help="configuration files").add_subparsers(dest="config_command", required=True)
    validate = cfg.add_parser("validate", help="check a config file; prints 'ok' or every error")
    validate.add_argument("file")
    validate.set_defaults(func=_cmd_config_validate)

    sim = sub.add_parser("sim", help="the simulated cell").add_subparsers(dest="sim_command", required=True)
    snap = sim.add_parser("snapshot", help="build a scene, take one view and one touch, write them")
    snap.add_argument("--seed", type=int, default=None)
    snap.add_argument("--out", required=True)
    snap.add_argument("--config", default=None, help="config file (default: the shipped sim.yaml)")
    snap.add_argument("--camera-replay", default=None, metavar="DIR",
                      help="take the camera's frames from a recording (cell camera record) instead of the camera")
    snap.set_defaults(func=_cmd_sim_snapshot)

    for module in pkgutil.iter_modules(commands.__path__):
        importlib.import_module(f"controller.commands.{module.name}").register(sub)

    bench = sub.add_parser("bench", help="run a benchmark and print JSON", add_help=False)
    bench.add_argument("name")
    bench.add_argument("args", nargs=argparse.REMAINDER)
    bench.set_defaults(func=_cmd_bench)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except CellError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
