"""The report's figures, drawn from the run directory's own files (cheap: two small PNGs).

- ``exploration.png``: each exploration step's entropy left in the occupancy grid (bits)
  and the points the cloud had after it, views and touches marked apart, with the
  ambiguity rounds' separating touches after them;
- ``estimate.png``: the estimated model (the final estimate's ``model_world.npy``) over the
  observed visuo-tactile cloud in three orthographic views of the world frame (top x-y,
  front x-z, side y-z) and, in simulation, over the true surface (``truth_surface.npy``).
The scene itself is the declutter phase's figure (the declutter graph over the top view).
"""

import json
from pathlib import Path

import numpy as np

from controller.phases.rounds import final_estimate, round_name, skipped

PLANES = (("top (x-y)", 0, 1), ("front (x-z)", 0, 2), ("side (y-z)", 1, 2))
MAX_POINTS = 1500  # per cloud in a panel: enough to see the shape, cheap to draw


def write_figures(run_dir: Path, report: dict) -> list[str]:
    """Draw what the run's files allow; returns the figures' paths relative to ``run_dir``."""
    import matplotlib

    matplotlib.use("Agg")
    run_dir = Path(run_dir)
    results = {r["phase"]: r for r in report["results"]}
    written = []
    if (run_dir / "phases" / "explore" / "steps.json").is_file():
        written.append(_exploration(run_dir, results))
    estimate = final_estimate(results)
    if estimate and (run_dir / "phases" / estimate / "model_world.npy").is_file():
        written.append(_estimate(run_dir, results, estimate, report.get("ground_truth")))
    return written


def _exploration(run_dir: Path, results: dict) -> str:
    import matplotlib.pyplot as plt

    steps = json.loads((run_dir / "phases" / "explore" / "steps.json").read_text())
    extra = []
    for r in range(1, 100):
        name = round_name("explore", r)
        if name not in results or skipped(results[name]):
            break
        extra += [(r, t) for t in json.loads((run_dir / "phases" / name / "touches.json").read_text())]
    fig, (ax_h, ax_n) = plt.subplots(1, 2, figsize=(9, 3.2))
    x = np.arange(1, len(steps) + 1)
    points = np.cumsum([s["new_points"] for s in steps])
    for kind, marker, colour in (("view", "o", "tab:blue"), ("touch", "^", "tab:orange")):
        k = np.array([s["kind"] == kind for s in steps], bool)
        hit = np.array([s.get("contacted") is not False for s in steps], bool)
        for filled in (True, False):
            sel = k & (hit == filled)
            label = f"{kind}" + ("" if filled else " (no contact)") if sel.any() else None
            ax_h.scatter(x[sel], [steps[i]["entropy_after_bits"] for i in np.flatnonzero(sel)], marker=marker,
                         facecolors=colour if filled else "none", edgecolors=colour, label=label, zorder=3)
            ax_n.scatter(x[sel], points[sel], marker=marker, facecolors=colour if filled else "none",
                         edgecolors=colour, zorder=3)
    ax_h.plot(x, [s["entropy_after_bits"] for s in steps], color="grey", lw=0.8)
    ax_n.plot(x, points, color="grey", lw=0.8)
    if extra:
        xe = len(steps) + np.arange(1, len(extra) + 1)
        pe = points[-1] + np.cumsum([t["new_points"] for _, t in extra]) if len(points) else np.zeros(len(extra))
        ax_n.scatter(xe, pe, marker="s", color="tab:red", label="separating touch (ambiguity round)", zorder=3)
        ax_n.legend(fontsize=7, loc="lower right")
    ax_h.set(xlabel="action", ylabel="grid entropy after (bits)", title="exploration: what is left unknown")
    ax_n.set(xlabel="action", ylabel="points in the cloud", title="the visuo-tactile cloud")
    ax_h.legend(fontsize=7)
    for ax in (ax_h, ax_n):
        ax.tick_params(labelsize=7)
        ax.title.set_fontsize(9)
    return _save(fig, run_dir / "exploration.png", run_dir)


def _estimate(run_dir: Path, results: dict, estimate: str, truth: dict | None) -> str:
    import matplotlib.pyplot as plt

    posed = _thin(np.load(run_dir / "phases" / estimate / "model_world.npy"))
    explored = [n for n in results if n.startswith("explore") and (run_dir / "phases" / n / "cloud.npy").is_file()]
    observed = np.load(run_dir / "phases" / explored[-1] / "cloud.npy") if explored else np.zeros((0, 3))
    surface_file = run_dir / "truth_surface.npy"
    surface = _thin(np.load(surface_file)) if truth and surface_file.is_file() else None
    rows = 2 if surface is not None else 1
    fig, axes = plt.subplots(rows, 3, figsize=(9, 3.0 * rows), squeeze=False)
    everything = np.vstack([c for c in (posed, observed, surface) if c is not None and len(c)])
    centre, half = everything.mean(axis=0), 0.55 * np.ptp(everything, axis=0).max()
    for col, (title, i, j) in enumerate(PLANES):
        top = axes[0, col]
        top.scatter(posed[:, i], posed[:, j], s=1, color="tab:blue", alpha=0.35, label="estimated model")
        top.scatter(observed[:, i], observed[:, j], s=4, color="black", label="observed cloud")
        top.set_title(f"{title}: estimate over the observed cloud", fontsize=8)
        if surface is not None:
            low = axes[1, col]
            low.scatter(surface[:, i], surface[:, j], s=1, color="tab:green", alpha=0.35, label="true surface")
            low.scatter(posed[:, i], posed[:, j], s=1, color="tab:blue", alpha=0.35, label="estimated model")
            low.set_title(f"{title}: estimate over the ground truth", fontsize=8)
        for ax in axes[:, col]:
            ax.set_xlim(centre[i] - half, centre[i] + half)
            ax.set_ylim(centre[j] - half, centre[j] + half)
            ax.set_aspect("equal")
            ax.locator_params(nbins=4)
            ax.tick_params(labelsize=6)
    axes[0, 0].legend(fontsize=6, loc="upper right", markerscale=4)
    if surface is not None:
        axes[1, 0].legend(fontsize=6, loc="upper right", markerscale=4)
    scores = f": ADI {truth['adi_m'] * 100:.2f} cm, ADD {truth['add_m'] * 100:.2f} cm" if truth and "adi_m" in truth else ""
    fig.suptitle(f"{estimate} (world frame, m){scores}", fontsize=9)
    return _save(fig, run_dir / "estimate.png", run_dir)


def _thin(points: np.ndarray) -> np.ndarray:
    step = max(1, len(points) // MAX_POINTS)
    return points[::step]


def _save(fig, path: Path, run_dir: Path) -> str:
    import os

    import matplotlib.pyplot as plt

    fig.tight_layout()
    tmp = path.with_name(f".{path.stem}.tmp.png")
    fig.savefig(tmp, dpi=80)
    plt.close(fig)
    os.replace(tmp, path)
    return str(path.relative_to(run_dir))
