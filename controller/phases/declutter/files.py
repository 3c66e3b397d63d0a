"""What the declutter phase writes: JSON written atomically, the top views, the graph drawn over the first one.

Files (docs/declutter.md): ``graph.json`` and ``plan.json`` (first view), ``graph.png``
(the graph over the top view, each planned action numbered), ``view_00.png`` (the
first top view), ``after_NN.png`` (the top view after action NN), ``graph_NN.json``
(the graph and plan each view gave) and ``result.json`` (the outcome).
"""

import json
import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from core.transforms import apply, invert  # noqa: E402
from perception.declutter_graph import graph_to_json  # noqa: E402

EDGE_COLOURS = {"overlap": "red", "proximity": "orange"}


def write_json(path: Path, data) -> None:
    """Write JSON to a sibling temporary file and rename it into place, so no file is ever half-written."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(data, indent=1))
    os.replace(tmp, path)


def _save(fig, path: Path) -> None:
    tmp = path.with_name(path.stem + ".tmp.png")
    fig.savefig(tmp, dpi=100, bbox_inches="tight")
    plt.close(fig)
    os.replace(tmp, path)


def project(points_world: np.ndarray, T_world_camera: np.ndarray, K: np.ndarray) -> np.ndarray:
    """(N, 2) pixel (u, v) of world points."""
    cam = apply(invert(T_world_camera), np.asarray(points_world, float))
    uvw = cam @ K.T
    return uvw[:, :2] / np.maximum(uvw[:, 2:3], 1e-9)


def _outline(ax, obs, T_world_camera, K, colour):
    fp = obs.footprint
    if len(fp) < 2:
        return
    z = obs.height_m if np.isfinite(obs.height_m) else 0.0
    uv = project(np.column_stack([fp, np.full(len(fp), z)]), T_world_camera, K)
    uv = np.vstack([uv, uv[:1]])
    ax.plot(uv[:, 0], uv[:, 1], "-", color=colour, lw=1.2)


def _top_view_figure(frame, seg, T_world_camera, K, title: str):
    fig, ax = plt.subplots(figsize=(6, 6))
    ax.imshow(frame.colour)
    for obs in seg.all_objects:
        _outline(ax, obs, T_world_camera, K, "lime" if obs.is_target else "white")
    ax.set_title(title, fontsize=9)
    ax.axis("off")
    return fig, ax


def write_view(out: Path, index: int, frame, seg, T_world_camera, K) -> None:
    """The top view taken before action ``index + 1`` (``view_00`` first, then ``after_NN``)."""
    name = "view_00.png" if index == 0 else f"after_{index:02d}.png"
    title = "first top view" if index == 0 else f"top view after action {index}"
    fig, _ = _top_view_figure(frame, seg, T_world_camera, K, f"{title}: {len(seg.all_objects)} objects")
    _save(fig, out / name)


def _centre_px(obs, T_world_camera, K) -> np.ndarray:
    z = obs.height_m if np.isfinite(obs.height_m) else 0.0
    c = obs.footprint.mean(axis=0)
    return project(np.array([[c[0], c[1], z]]), T_world_camera, K)[0]


def write_graph(out: Path, stem: str, frame, seg, graph, order: list[str], T_world_camera, K) -> None:
    """``stem.json``, ``plan.json`` and ``stem.png``: the graph over the top view, planned actions numbered."""
    data = graph_to_json(graph)
    write_json(out / f"{stem}.json", data)
    write_json(out / "plan.json", {"target": data["target"],
                                   "actions": [{"step": k + 1, "object": n, "action": graph.nodes[n]["action"]}
                                               for k, n in enumerate(order)]})
    fig, ax = _top_view_figure(frame, seg, T_world_camera, K,
                               f"declutter graph: {graph.number_of_edges()} edges, {len(order)} planned actions")
    centres = {o.name: _centre_px(o, T_world_camera, K) for o in seg.all_objects}
    for a, b, d in graph.edges(data=True):
        kind = "overlap" if "overlap" in d["kinds"] else "proximity"
        ax.annotate("", xy=centres[b], xytext=centres[a],
                    arrowprops={"arrowstyle": "->", "color": EDGE_COLOURS[kind], "lw": 1.0, "shrinkA": 6, "shrinkB": 6})
    for k, name in enumerate(order):
        u, v = centres[name]
        ax.text(u, v, str(k + 1), color="black", fontsize=9, ha="center", va="center",
                bbox={"boxstyle": "circle", "fc": "yellow", "ec": "black"})
    if seg.target is not None:
        u, v = centres["target"]
        ax.text(u, v, "T", color="black", fontsize=9, ha="center", va="center",
                bbox={"boxstyle": "round", "fc": "lime", "ec": "black"})
    ax.plot([], [], color="red", label="overlap (rests or leans on)")
    ax.plot([], [], color="orange", label="proximity (closer than the finger clearance)")
    ax.legend(loc="lower left", fontsize=7)
    _save(fig, out / f"{stem}.png")
