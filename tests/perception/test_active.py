"""The joint choice of view or touch, and the baselines' order."""

import numpy as np
import pytest

from core.errors import PerceptionError
from core.transforms import look_at
from perception.active import Budget, Costs, Selector
from perception.information_gain import expected_gains, sweep_bundle, view_bundle
from perception.occupancy import OccupancyGrid

COSTS = Costs(view=2.0, touch=10.0, transparent_view_weight=0.002, min_net_gain=5.0)
K = np.array([[252.4, 0, 257.3], [0, 252.5, 258.8], [0, 0, 1]])


def _unknown_scene_gains():
    """Gains of one hemisphere view and two side touches on a fresh grid around a target."""
    grid = OccupancyGrid([-0.08, -0.08, 0.0], [0.08, 0.08, 0.2], 0.005, prior=0.2, clamp=6.0)
    view = view_bundle(grid, look_at([0.0, 0.35, 0.45], [0.0, 0.0, 0.1]), K, (512, 512), 2.88, 900)
    pad = np.array([[x, -0.13, z] for x in (-0.01, -0.005, 0.0, 0.005, 0.01) for z in (0.09, 0.095, 0.1, 0.105)])
    touches = [sweep_bundle(pad, [0.0, 1.0, 0.0], 0.13), sweep_bundle(pad + [0, 0, 0.03], [0.0, 1.0, 0.0], 0.13)]
    gains = expected_gains(grid, [view, *touches])
    return gains[:1], gains[1:]


def _selector(strategy, transparent=False, budget=Budget(3, 5), seed=0):
    return Selector(strategy, budget, COSTS, transparent, np.random.default_rng(seed))


def test_an_opaque_target_starts_with_a_view():
    views, touches = _unknown_scene_gains()
    assert _selector("active").choose(views, touches).kind == "view"


def test_a_transparent_target_chooses_touches():
    views, touches = _unknown_scene_gains()
    selector = _selector("active", transparent=True)
    assert [selector.choose(views, touches).kind for _ in range(2)] == ["touch", "touch"]


def test_active_never_repeats_an_action_and_stops_on_low_gain():
    selector = _selector("active", budget=Budget(0, 5))
    picks = [selector.choose([], [30.0, 40.0, 12.0]) for _ in range(3)]
    assert [p.index for p in picks[:2]] == [1, 0]
    assert picks[2] is None  # 12 - 10 bits is below the 5-bit threshold


def test_budgets_bound_each_sensor_and_the_single_sensor_strategies():
    views, touches = np.full(4, 500.0), np.full(6, 500.0)
    kinds = lambda s: [c.kind for c in iter(lambda: s.choose(views, touches), None)]  # noqa: E731
    assert sorted(kinds(_selector("active"))) == ["touch"] * 5 + ["view"] * 3
    assert kinds(_selector("vision_only")) == ["view"] * 3
    assert kinds(_selector("touch_only")) == ["touch"] * 5


def test_uniform_goes_in_order_views_first_and_random_is_seeded():
    views, touches = np.zeros(4), np.zeros(6)
    uniform = _selector("uniform", budget=Budget(2, 3))
    picks = [(c.kind, c.index) for c in iter(lambda: uniform.choose(views, touches), None)]
    assert picks == [("view", 0), ("view", 1), ("touch", 0), ("touch", 1), ("touch", 2)]
    first = _selector("random", seed=3)
    second = _selector("random", seed=3)
    seq = lambda s: [(c.kind, c.index) for c in iter(lambda: s.choose(views, touches), None)]  # noqa: E731
    assert seq(first) == seq(second)


def test_an_unknown_strategy_is_refused_by_name():
    with pytest.raises(PerceptionError, match="strategy='greedy'"):
        _selector("greedy")


def test_a_refunded_action_is_not_repeated_and_not_counted():
    selector = _selector("active", budget=Budget(0, 1))
    first = selector.choose([], [40.0, 30.0])
    selector.refund(first)  # e.g. SafeArm refused the way to it
    second = selector.choose([], [40.0, 30.0])
    assert (first.index, second.index) == (0, 1) and selector.choose([], [40.0, 30.0]) is None
