"""The declutter graph on hand-built scenes with known graphs, and plan minimality by brute force."""

import numpy as np
import pytest

from config.schema import DeclutterConfig
from core.errors import PerceptionError
from core.polygons import intersection_area, polygon_distance
from perception.declutter_graph import (GraphObject, blockers, brute_force_minimum, build_graph,
                                        largest_first_removals, plan_removals, removable, target_free)

CFG = DeclutterConfig()


def square(cx, cy, half):
    return np.array([[cx - half, cy - half], [cx + half, cy - half], [cx + half, cy + half], [cx - half, cy + half]])


def obj(name, cx, cy, half, height, target=False):
    return GraphObject(name, square(cx, cy, half), height, target)


def kinds(g, a, b):
    return set(g.edges[a, b]["kinds"]) if g.has_edge(a, b) else set()


def test_polygons():
    assert intersection_area(square(0, 0, 0.05), square(0.05, 0, 0.05)) == pytest.approx(0.005)
    assert polygon_distance(square(0, 0, 0.05), square(0.2, 0, 0.05)) == pytest.approx(0.1)
    assert polygon_distance(square(0, 0, 0.05), square(0.02, 0, 0.01)) == 0.0


def test_stack_tops_go_first():
    # target under a lid, a card on the lid; a far box plays no part
    g = build_graph([obj("target", 0, 0, 0.04, 0.10, True), obj("lid", 0, 0, 0.05, 0.11),
                     obj("card", 0.01, 0, 0.03, 0.12), obj("far", 0.3, 0.3, 0.03, 0.1)], CFG)
    assert "overlap" in kinds(g, "lid", "target") and "overlap" in kinds(g, "card", "lid")
    assert not g.has_edge("target", "lid") or "overlap" not in kinds(g, "target", "lid")
    plan = [r.name for r in plan_removals(g)]
    assert plan == ["card", "lid"]
    assert "far" not in g.predecessors("target")


def test_ring_of_neighbours():
    ring = [obj(f"n{k}", 0.07 * np.cos(a), 0.07 * np.sin(a), 0.02, 0.08)
            for k, a in enumerate(np.linspace(0, 2 * np.pi, 6, endpoint=False))]
    outer = [obj("o1", 0.25, 0.0, 0.02, 0.08)]
    g = build_graph([obj("target", 0, 0, 0.035, 0.1, True), *ring, *outer], CFG)
    assert blockers(g) == {r.name for r in ring}
    assert all(kinds(g, r.name, "target") == {"proximity"} for r in ring)
    assert sorted(r.name for r in plan_removals(g)) == sorted(r.name for r in ring)
    assert brute_force_minimum(g) == 6


def test_lone_target():
    g = build_graph([obj("target", 0, 0, 0.04, 0.1, True), obj("far", 0.3, 0, 0.03, 0.1)], CFG)
    assert g.in_degree("target") == 0 and plan_removals(g) == [] and brute_force_minimum(g) == 0


def test_unknown_height_target_lies_under_what_covers_it():
    g = build_graph([obj("target", 0, 0, 0.04, float("nan"), True), obj("lid", 0, 0, 0.03, 0.05)], CFG)
    assert "overlap" in kinds(g, "lid", "target")


def test_edges_carry_the_source_action():
    g = build_graph([obj("target", 0, 0, 0.04, 0.1, True), obj("lid", 0, 0, 0.05, 0.11)], CFG,
                    actions={"lid": "grasp", "target": "none"})
    assert g.edges["lid", "target"]["action"] == "grasp"
    assert plan_removals(g)[0].action == "grasp"


def test_two_targets_refused():
    with pytest.raises(PerceptionError, match="targets"):
        build_graph([obj("target", 0, 0, 0.04, 0.1, True), obj("t2", 0.2, 0, 0.04, 0.1, True)], CFG)


def random_scene(rng, n):
    objs = [obj("target", 0, 0, 0.035, rng.uniform(0.05, 0.2), True)]
    for k in range(n):
        objs.append(obj(f"o{k}", *rng.normal(0, 0.06, 2), rng.uniform(0.015, 0.05), rng.uniform(0.02, 0.3)))
    return build_graph(objs, CFG)


@pytest.mark.parametrize("seed", range(60))
def test_plan_is_minimal_and_valid_by_brute_force(seed):
    rng = np.random.default_rng(seed)
    g = random_scene(rng, int(rng.integers(2, 8)))
    plan = [r.name for r in plan_removals(g)]
    removed = set()
    for name in plan:  # every step is allowed when it is taken: nothing still lies on it
        assert removable(g, name, removed), (name, removed)
        removed.add(name)
    assert target_free(g, removed)
    assert len(plan) == brute_force_minimum(g)
    assert len(largest_first_removals(g)) >= len(plan)
