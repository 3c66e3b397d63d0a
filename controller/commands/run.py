"""``cell run``: one cycle of the cell under the supervisor (docs/supervisor.md).

    cell run --sim [--seed N] [--category C] [--stack direct|protocol]   the simulated cell
    cell run [--config config/cell.yaml] [--category C]                 the real cell
    cell run --resume RUN_DIR                                           continue a run where it stopped

Prints where the report is (or why the cell is held and how to resume). Exit codes: 0 the
cycle completed, 3 held (resumable), 4 stopped, 5 aborted, 1 a cell error, 2 a usage error.
"""

from pathlib import Path

from config.loader import load_config, shipped_path
from controller.cycle import DEFAULT_SIM_STACK, SIM_STACKS
from core.errors import ConfigError


def register(subparsers) -> None:
    p = subparsers.add_parser("run", help="run one cycle of the cell (--sim: the simulated cell)")
    p.add_argument("--sim", action="store_true", help="the simulated cell (config/sim.yaml by default)")
    p.add_argument("--config", default=None, help="config file (default: shipped sim.yaml / cell.yaml)")
    p.add_argument("--seed", type=int, default=None, help="sim: scene seed (default: simulation.seed)")
    p.add_argument("--category", default=None,
                   help="the target's category for the reconstruction network (sim default: the scene's)")
    p.add_argument("--stack", choices=SIM_STACKS, default=DEFAULT_SIM_STACK,
                   help="sim: behind the real client stacks and protocol fakes (protocol, the default) or the "
                        "simulated devices in this process (direct: faster, no drivers)")
    p.add_argument("--runs-dir", default=None, help="where run directories go (default: supervisor.runs_dir)")
    p.add_argument("--resume", default=None, metavar="RUN_DIR", help="continue this run from its last done phase")
    p.set_defaults(func=cmd_run)


def cmd_run(args) -> int:
    from controller.cycle import Job, check_resume_dir, describe, run_cycle

    resume = check_resume_dir(args.resume)
    config = load_config(args.config or shipped_path("sim" if args.sim else "cell"))
    seed = config.simulation.seed if args.seed is None else args.seed
    category = args.category
    if args.sim and category is None and resume is None:
        category = _scene_category(config, seed)
    job = Job(sim=args.sim, seed=seed, category=category, stack=args.stack)
    runs_dir = Path(args.runs_dir or config.supervisor.runs_dir)
    outcome = run_cycle(config, job, runs_dir=runs_dir, resume=resume)
    print(describe(outcome))
    return outcome.exit_code


def _scene_category(config, seed: int) -> str:
    """The category an operator would name for this scene's target: in sim, the scene generator's.

    The network is category-level: the operator says what kind of object is sought (a mug, a
    bottle); the simulated operator reads it off the scene it generated. Only the category name
    crosses over, never a pose or a shape.
    """
    from sim_fakes.world import generate_scene

    world = generate_scene(config.simulation, config.geometry.table, seed)
    if world.target is None:
        raise ConfigError(f"--seed {seed}: the generated scene has no target; pick another seed")
    return world.target.shape.category
