"""touch_information: which touch line would settle an ambiguous registration."""

import numpy as np

from perception.registration import Hypothesis, touch_disagreement, touch_information


def sphere_cap_model(n=1500, seed=0):
    rng = np.random.default_rng(seed)
    v = rng.normal(size=(n, 3))
    return 0.05 * v / np.linalg.norm(v, axis=1, keepdims=True)


def test_with_one_hypothesis_a_touch_away_from_what_was_seen_ranks_first():
    model = sphere_cap_model()
    seen = model[model[:, 0] > 0.03]  # only the +x side was observed
    best = [Hypothesis(np.eye(4), np.ones(3), 0.001, 1.0)]
    origins = np.array([[0.2, 0.0, 0.0], [-0.2, 0.0, 0.0], [0.0, 0.2, 0.5]])
    directions = np.array([[-1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])  # +x side, -x side, a miss
    score = touch_information(model, best, origins, directions, seen)
    assert np.allclose(touch_disagreement(model, best, origins, directions).score, 0.0)  # nothing to separate
    assert score[1] > 0.05 > score[0] and score[2] == 0.0


def test_batches_give_the_same_scores_as_one_pass(monkeypatch):
    from perception.registration import discrimination

    model = sphere_cap_model()
    turn = np.eye(4)
    turn[:3, 3] = [0.01, 0.0, 0.0]
    hyps = [Hypothesis(np.eye(4), np.ones(3), 0.001, 1.0), Hypothesis(turn, np.ones(3), 0.0011, 0.9)]
    rng = np.random.default_rng(1)
    origins = rng.normal(0, 0.2, (40, 3))
    directions = -origins
    whole = touch_information(model, hyps, origins, directions, model[:100])
    monkeypatch.setattr(discrimination, "LINE_BATCH_ELEMENTS", 7 * len(model) * len(hyps))  # 7 lines a batch
    assert np.allclose(touch_information(model, hyps, origins, directions, model[:100]), whole)
