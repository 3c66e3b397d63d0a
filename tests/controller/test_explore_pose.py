"""active_pose: the touch after the budget is the one that tells the pose hypotheses apart."""

from types import SimpleNamespace

import numpy as np
import pytest

from controller.phases.explore_pose import PoseCheck, PoseEstimate, _next_touch
from core.transforms import make_T
from perception.active import Budget, Costs, Selector
from perception.registration import Hypothesis, Registration


def _model():
    """An L-shaped block (m): a 6 x 4 x 8 cm column with a 4 cm foot along +x, 5 mm spacing."""
    g = np.stack(np.meshgrid(*[np.arange(0, 0.1001, 0.005)] * 3, indexing="ij"), -1).reshape(-1, 3)
    column = (g[:, 0] <= 0.06) & (g[:, 1] <= 0.04) & (g[:, 2] <= 0.08)
    foot = (g[:, 0] <= 0.10) & (g[:, 1] <= 0.04) & (g[:, 2] <= 0.02)
    return g[column | foot]


def _touch(start, direction):
    start, direction = np.asarray(start, float), np.asarray(direction, float)
    return SimpleNamespace(start=start, direction=direction, max_travel_m=0.3, pad_points=start[None],
                           bare_points=np.zeros((0, 3)))


class _NoSurfaceKnown:
    voxel = 0.005

    def distance_to(self, origins, direction, max_m, p_min, p_flat=None):
        return np.full(len(origins), np.inf)


def test_active_pose_picks_the_touch_whose_contact_differs_across_hypotheses():
    model = _model()
    # Two hypotheses 3 cm apart along x: a line from +x at the column's height meets the model
    # 3 cm apart under them; a line from above the column meets its top at the same height.
    hyps = [Hypothesis(np.eye(4), np.ones(3), 1e-3, 1.0),
            Hypothesis(make_T(None, [0.03, 0.0, 0.0]), np.ones(3), 1e-3, 1.0, 0.0, 0.03)]
    reg = Registration(np.eye(4), hypotheses=hyps, ambiguous=True, ambiguity_reason="rival hypothesis")
    estimate = PoseEstimate(model, reg, model)
    from_side = _touch([0.3, 0.02, 0.05], [-1.0, 0.0, 0.0])
    from_above = _touch([0.045, 0.02, 0.3], [0.0, 0.0, -1.0])
    act = SimpleNamespace(result=SimpleNamespace(touches=[from_above, from_side], grid=_NoSurfaceKnown()))
    selector = Selector("active_pose", Budget(3, 5), Costs(2.0, 10.0, 0.002, 5.0), False, np.random.default_rng(0))
    gains = np.array([80.0, 20.0])  # by gain alone the touch from above would win
    check = PoseCheck(8, True, "rival hypothesis", 2, 0.0)
    choice = _next_touch(act, selector, gains, estimate, check)
    assert (choice.kind, choice.index) == ("touch", 1)
    assert check.disagreement_m == pytest.approx(0.015, abs=0.004)  # RMS spread of two contacts 3 cm apart
    # A touch already done is not chosen again; with one hypothesis left, the gain decides.
    selector.done["touch"].add(1)
    assert _next_touch(act, selector, gains, estimate, PoseCheck(9, True, "", 2, 0.0)).index == 0
    one = PoseEstimate(model, Registration(np.eye(4), hypotheses=hyps[:1], ambiguous=True), model)
    selector.done["touch"].clear()
    assert _next_touch(act, selector, gains, one, PoseCheck(9, True, "", 1, 0.0)).index == 0


def test_active_pose_without_a_category_is_refused_by_name(sim_config):
    from controller.phases.explore import ExplorationTarget, run_exploration
    from core.errors import PerceptionError

    target = ExplorationTarget(np.zeros(3), np.ones(3), False, lambda frame: None, np.zeros((0, 3)))
    dev = SimpleNamespace(config=sim_config)
    with pytest.raises(PerceptionError, match="active_pose.*category"):
        run_exploration(dev, target, strategy="active_pose")
