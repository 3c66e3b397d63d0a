"""``cell explore --sim``: run the explore phase alone on the simulated cell.

Writes ``cloud.ply`` (the target's visuo-tactile cloud, world frame, with normals,
a per-point ``source`` (0 camera, 1 touch) and ``step``), ``grid.npz`` (log-odds,
entropy and the box), ``step_NN.png`` (the grid's entropy slices and the chosen
action) and ``exploration.json`` (steps, timings and the oracle inputs used).
"""

import json
import shutil
from pathlib import Path

import numpy as np

from config.loader import load_config, shipped_path
from core.errors import ConfigError
from perception.active import STRATEGIES, Budget


def register(subparsers) -> None:
    p = subparsers.add_parser("explore", help="phase 2 alone: shared active exploration of the target")
    p.add_argument("--sim", action="store_true", help="the simulated cell (required: the real cell is not assembled)")
    p.add_argument("--config", default=None, help="config file (default: the shipped sim.yaml)")
    p.add_argument("--seed", type=int, default=None, help="scene seed (default: simulation.seed)")
    p.add_argument("--strategy", default="active", choices=STRATEGIES)
    p.add_argument("--budget", default=None, metavar="VIEWS,TOUCHES",
                   help="override the seed's budget (3 views + 5 touches opaque, 20 touches transparent)")
    p.add_argument("--out", default="runs/explore", help="directory to write")
    p.set_defaults(func=cmd_explore)


def parse_budget(text: str | None) -> Budget | None:
    if text is None:
        return None
    try:
        views, touches = (int(v) for v in text.split(","))
    except ValueError:
        raise ConfigError(f"--budget {text!r}: give VIEWS,TOUCHES as two integers, e.g. --budget 3,5") from None
    if views < 0 or touches < 0:
        raise ConfigError(f"--budget {text!r}: counts must be >= 0")
    return Budget(views, touches)


def cmd_explore(args) -> int:
    if not args.sim:
        raise ConfigError("cell explore needs --sim: the real cell's devices are not assembled into phases yet")
    from controller.phases.explore import run_exploration
    from controller.phases.explore_actions import sim_exploration_devices
    from controller.phases.explore_oracle import ORACLE_USED, oracle_target
    from sim_fakes.world import SimCell

    budget = parse_budget(args.budget)
    config = load_config(args.config or shipped_path("sim"))
    out = Path(args.out)
    tmp = out.with_name(out.name + ".partial")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    cell = SimCell(config, args.seed)
    rng = np.random.default_rng(cell.seed)
    with cell:
        target = oracle_target(cell, rng)
        result = run_exploration(sim_exploration_devices(cell), target, strategy=args.strategy, budget=budget,
                                 rng=rng, on_step=lambda res, choice: write_step_png(res, tmp))
    write_ply(result.cloud, tmp / "cloud.ply")
    result.grid.to_npz(tmp / "grid.npz")
    record = {"seed": cell.seed, "strategy": args.strategy, "target": cell.world.target.shape.category,
              "material": cell.world.target.material, "stopped": result.stopped, "oracle_used": list(ORACLE_USED),
              "candidates": {"views": len(result.views), "touches": len(result.touches), "build_s": result.candidates_s},
              "entropy_start_bits": result.entropy_start_bits,
              "steps": [vars(s) for s in result.steps], "decision_times_s": result.decision_times_s}
    (tmp / "exploration.json").write_text(json.dumps(record, indent=1))
    if out.exists():
        shutil.rmtree(out)
    tmp.rename(out)
    kinds = [s.kind for s in result.steps]
    print(f"explore seed {cell.seed} ({args.strategy}) -> {out}: {kinds.count('view')} views, "
          f"{kinds.count('touch')} touches, {len(result.cloud)} cloud points, stopped on {result.stopped}")
    return 0


def write_ply(cloud, path: Path) -> None:
    """ASCII PLY with normals, source and step per point (Open3D reads the xyz and normals)."""
    header = ["ply", "format ascii 1.0", f"element vertex {len(cloud)}",
              *(f"property float {n}" for n in ("x", "y", "z", "nx", "ny", "nz")),
              "property uchar source", "property int step", "end_header"]
    rows = np.column_stack([cloud.points, cloud.normals])
    lines = [" ".join(f"{v:.6f}" for v in r) + f" {s} {k}" for r, s, k in zip(rows, cloud.source, cloud.step)]
    path.write_text("\n".join(header + lines) + "\n")


def write_step_png(result, out: Path) -> None:
    """The grid's entropy through the box centre (top and side) and the action just taken."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    grid, step = result.grid, result.steps[-1]
    H = grid.entropy()
    mid = [n // 2 for n in grid.shape]
    fig, (top, side) = plt.subplots(1, 2, figsize=(9, 4.5))
    ext_xy = [grid.lo[0], grid.hi[0], grid.lo[1], grid.hi[1]]
    ext_xz = [grid.lo[0], grid.hi[0], grid.lo[2], grid.hi[2]]
    top.imshow(H[:, :, mid[2]].T, origin="lower", extent=ext_xy, vmin=0, vmax=1, cmap="magma")
    side.imshow(H[:, mid[1], :].T, origin="lower", extent=ext_xz, vmin=0, vmax=1, cmap="magma")
    if step.kind == "touch":
        t = result.touches[step.index]
        end = t.start + t.direction * t.max_travel_m
        top.annotate("", end[:2], t.start[:2], arrowprops={"color": "cyan", "width": 1.5})
        side.annotate("", end[[0, 2]], t.start[[0, 2]], arrowprops={"color": "cyan", "width": 1.5})
    else:
        eye = result.views[step.index].T_world_camera[:3, 3]
        centre = 0.5 * (grid.lo + grid.hi)
        d = (centre - eye) / np.linalg.norm(centre - eye) * 0.5 * np.linalg.norm(grid.hi - grid.lo)
        for ax, axes in ((top, [0, 1]), (side, [0, 2])):
            ax.annotate("", centre[axes], (centre - d)[axes], arrowprops={"color": "lime", "width": 1.5})
    top.set(title=f"step {len(result.steps)}: {step.kind} {step.index}, gain {step.expected_gain_bits:.0f} bits",
            xlabel="x (m)", ylabel="y (m)")
    side.set(title=f"entropy {step.entropy_after_bits:.0f} bits", xlabel="x (m)", ylabel="z (m)")
    fig.tight_layout()
    fig.savefig(out / f"step_{len(result.steps):02d}.png", dpi=90)
    plt.close(fig)
