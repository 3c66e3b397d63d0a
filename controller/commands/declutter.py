"""``cell declutter --sim [--seed N] [--out DIR] [--config FILE]``: the declutter phase alone.

Builds the seeded simulated scene, runs ``run_declutter`` and writes the graph and
plan (JSON, PNG), the top view after every action and ``result.json`` into DIR.
Prints the outcome and its reason in one line; exits 0 when the target was freed,
3 for any other outcome the supervisor acts on (ask the operator, abort).
"""

from pathlib import Path

from config.loader import load_config, shipped_path
from core.errors import ConfigError, SceneError


def register(subparsers) -> None:
    p = subparsers.add_parser("declutter", help="run the declutter phase alone (simulated cell)")
    p.add_argument("--sim", action="store_true", help="on the simulated cell (the only cell assembled today)")
    p.add_argument("--seed", type=int, default=None, help="scene seed (default: simulation.seed)")
    p.add_argument("--out", default="runs/declutter", help="run directory (default: runs/declutter)")
    p.add_argument("--config", default=None, help="config file (default: the shipped sim.yaml)")
    p.add_argument("--policy", choices=("graph", "largest_first"), default="graph",
                   help="graph: fewest removals (default); largest_first: the baseline")
    p.set_defaults(func=cmd_declutter)


def cmd_declutter(args) -> int:
    if not args.sim:
        raise ConfigError("cell declutter needs --sim: the real drivers are not yet assembled into a cell "
                          "(controller.assembly)")
    from controller.phases.declutter.devices import sim_devices
    from controller.phases.declutter.run import run_declutter
    from sim_fakes.world import SimCell

    config = load_config(args.config or shipped_path("sim"))
    try:
        cell = SimCell(config, args.seed)
    except SceneError as exc:
        raise SceneError(f"seed {args.seed}: the scene cannot be built: {exc}") from exc
    with cell:
        result = run_declutter(sim_devices(cell, config), config, Path(args.out), policy=args.policy)
    print(f"declutter seed {cell.seed}: {result.outcome.value} after {len(result.actions)} actions "
          f"({result.views} views) -> {args.out}: {result.reason}")
    return 0 if result.freed else 3
