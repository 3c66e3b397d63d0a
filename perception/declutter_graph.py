"""The declutter graph: which objects cover or crowd which, and the fewest removals
that free the target.

Nodes are object names with their footprint (world xy polygon), height (m) and the
action that would remove them (``grasp``, ``push`` or ``none`` when neither is
possible). Edges i -> j say i is in j's way:
- overlap: i's footprint and j's share at least ``min_overlap_area_m2`` and i's top is
  ``overlap_height_margin_m`` higher (i rests or leans on j); a target of unknown
  height (transparent) is taken to lie under anything over its footprint; another
  object of unknown height gets no overlap edge (which one is higher is not known);
- proximity: i's footprint is closer to j's than ``finger_clearance_m`` (both ways);
- an object seen covering the target in the image (``covers_target``) gets an overlap
  edge into it, so a target mostly hidden under a lid is still freed.
Every edge carries its source's action, the one that removes it.

Removal rule: an object may be removed once every object lying on it (overlap
predecessor) is gone; the target itself is never removed. The target is free when
no remaining object has an edge into it.
"""

from collections import deque
from dataclasses import dataclass
from typing import Callable, Iterable

import networkx as nx
import numpy as np

from config.schema import DeclutterConfig
from core.errors import PerceptionError
from core.polygons import intersection_area, polygon_area, polygon_distance

ACTIONS = ("grasp", "push", "none")
BRUTE_FORCE_MAX_OBJECTS = 16


@dataclass(frozen=True)
class GraphObject:
    """What the graph needs of an object: name, convex footprint (K, 2), height (m, NaN unknown)."""

    name: str
    footprint: np.ndarray
    height_m: float
    is_target: bool = False


@dataclass(frozen=True)
class Removal:
    """One planned action: remove ``name`` with ``action``; ``frees`` are the edges it removes."""

    name: str
    action: str
    frees: tuple[tuple[str, str], ...]


def build_graph(objects: Iterable, config: DeclutterConfig, actions: dict[str, str] | None = None) -> nx.DiGraph:
    """The graph over ``objects`` (anything with name, footprint, height_m, is_target)."""
    objects = list(objects)
    actions = actions or {}
    g = nx.DiGraph()
    targets = [o.name for o in objects if o.is_target]
    if len(targets) > 1:
        raise PerceptionError(f"the declutter graph got {len(targets)} targets {targets}; give exactly one")
    g.graph["target"] = targets[0] if targets else None
    for o in objects:
        action = actions.get(o.name, "none" if o.is_target else "push")
        if action not in ACTIONS:
            raise PerceptionError(f"object {o.name}: action {action!r} is not one of {ACTIONS}")
        g.add_node(o.name, footprint=np.asarray(o.footprint), height_m=float(o.height_m), is_target=o.is_target,
                   action=action, area_m2=polygon_area(np.asarray(o.footprint)))
    for o in objects:  # seen covering the target in the image: an overlap edge whatever the footprints say
        if getattr(o, "covers_target", False) and g.graph["target"] is not None:
            g.add_edge(o.name, g.graph["target"], kinds=("overlap",))
    for i, a in enumerate(objects):
        for b in objects[i + 1:]:
            for kind, src, dst in _relations(a, b, config):
                if g.has_edge(src, dst):
                    g.edges[src, dst]["kinds"] = tuple(sorted(set(g.edges[src, dst]["kinds"]) | {kind}))
                else:
                    g.add_edge(src, dst, kinds=(kind,))
    for src, dst in g.edges:
        g.edges[src, dst]["action"] = g.nodes[src]["action"]
    return g


def _relations(a, b, config: DeclutterConfig):
    fa, fb = np.asarray(a.footprint), np.asarray(b.footprint)
    unknown = [o for o in (a, b) if np.isnan(o.height_m) and not o.is_target]
    if not unknown and intersection_area(fa, fb) >= config.min_overlap_area_m2:
        ha, hb = a.height_m, b.height_m
        margin = config.overlap_height_margin_m
        if (np.isnan(hb) and not np.isnan(ha)) or ha > hb + margin:
            yield "overlap", a.name, b.name
        elif (np.isnan(ha) and not np.isnan(hb)) or hb > ha + margin:
            yield "overlap", b.name, a.name
    if polygon_distance(fa, fb) < config.finger_clearance_m:
        yield "proximity", a.name, b.name
        yield "proximity", b.name, a.name


def _target(g: nx.DiGraph) -> str:
    target = g.graph.get("target")
    if target is None or target not in g:
        raise PerceptionError("the declutter graph has no target node; the target was not found")
    return target


def lying_on(g: nx.DiGraph, name: str) -> set[str]:
    """Objects resting or leaning on ``name`` (its overlap predecessors), the target left out."""
    target = g.graph.get("target")
    return {p for p in g.predecessors(name) if p != target and "overlap" in g.edges[p, name]["kinds"]}


def blockers(g: nx.DiGraph) -> set[str]:
    """Objects with an edge into the target."""
    target = _target(g)
    return set(g.predecessors(target))


def plan_removals(g: nx.DiGraph) -> list[Removal]:
    """The fewest removals that free the target, tops first.

    Every blocker must go, and with it everything lying on it (recursively): that
    closure is the smallest set any valid sequence removes, and it is ordered so that
    nothing is removed while something still lies on it; ties go higher objects first.
    """
    need, queue = set(), deque(blockers(g))
    while queue:
        name = queue.popleft()
        if name not in need:
            need.add(name)
            queue.extend(lying_on(g, name) - need)
    order, removed = [], set()
    while len(order) < len(need):
        ready = [n for n in need - removed if lying_on(g, n) <= removed]
        if not ready:
            raise PerceptionError(f"objects {sorted(need - removed)} lie on each other in a circle; "
                                  "the scene cannot be ordered (check the segmentation)")
        best = max(ready, key=lambda n: (np.nan_to_num(g.nodes[n]["height_m"]), n))
        order.append(best)
        removed.add(best)
    return [Removal(n, g.nodes[n]["action"], tuple((n, d) for d in g.successors(n))) for n in order]


def removable(g: nx.DiGraph, name: str, removed: set[str]) -> bool:
    """True when ``name`` may be removed after ``removed``: not the target, nothing left on it."""
    return name != g.graph.get("target") and name not in removed and lying_on(g, name) <= removed


def target_free(g: nx.DiGraph, removed: set[str]) -> bool:
    return blockers(g) <= removed


def brute_force_minimum(g: nx.DiGraph) -> int | None:
    """Fewest removals that free the target, by breadth-first search over every removal order.

    Exhaustive (2^n states): for scoring and for checking ``plan_removals``; None when
    no order frees the target.
    """
    _target(g)
    if g.number_of_nodes() > BRUTE_FORCE_MAX_OBJECTS:
        raise PerceptionError(f"brute force over {g.number_of_nodes()} objects is too large "
                              f"(at most {BRUTE_FORCE_MAX_OBJECTS})")
    start = frozenset()
    seen, frontier = {start}, deque([(start, 0)])
    while frontier:
        removed, depth = frontier.popleft()
        if target_free(g, set(removed)):
            return depth
        for name in g.nodes:
            if removable(g, name, set(removed)):
                nxt = removed | {name}
                if nxt not in seen:
                    seen.add(nxt)
                    frontier.append((nxt, depth + 1))
    return None


def largest_first_removals(g: nx.DiGraph, size: Callable[[str], float] | None = None) -> list[str]:
    """The baseline (Danielczuk et al.): remove the largest removable object until the target is free."""
    size = size or (lambda n: g.nodes[n]["area_m2"])
    removed: list[str] = []
    while not target_free(g, set(removed)):
        ready = [n for n in g.nodes if removable(g, n, set(removed))]
        if not ready:
            break
        removed.append(max(ready, key=lambda n: (size(n), n)))
    return removed


def graph_to_json(g: nx.DiGraph) -> dict:
    """Nodes (footprint, height, action) and edges (kinds, action) as plain JSON."""
    return {
        "target": g.graph.get("target"),
        "nodes": [{"name": n, "is_target": d["is_target"], "action": d["action"],
                   "height_m": None if np.isnan(d["height_m"]) else round(d["height_m"], 4),
                   "footprint_xy_m": np.round(d["footprint"], 4).tolist()} for n, d in g.nodes(data=True)],
        "edges": [{"from": a, "to": b, "kinds": list(d["kinds"]), "action": d["action"]}
                  for a, b, d in g.edges(data=True)],
    }
