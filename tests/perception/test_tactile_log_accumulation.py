"""The temporal log's counts and times, and the single-task assumption on spurious labels."""

import numpy as np
import pytest

from core.errors import PerceptionError
from perception.tactile_log import GRASPED, IN, NONE, ON, UNDER, TactileLog, single_task


def test_counts_first_and_last_times_per_point_and_type():
    log = TactileLog(np.zeros((3, 3)))
    log.add(0.1, np.array([GRASPED, NONE, ON]))
    log.add(0.2, np.array([GRASPED, IN, NONE]))
    log.add(0.3, np.array([NONE, IN, ON]))
    assert log.counts[0].tolist() == [1, 2, 0, 0, 0] and log.counts[1, IN] == 2
    assert log.first_t[0, GRASPED] == 0.1 and log.last_t[0, GRASPED] == 0.2
    assert log.first_t[2, ON] == 0.1 and log.last_t[2, ON] == 0.3
    assert np.isnan(log.first_t[1, GRASPED]) and log.labels.shape == (3, 3)
    assert log.summary_types(sta=False).tolist() == [GRASPED, IN, ON]


def test_single_task_drops_injected_spurious_contacts():
    rng = np.random.default_rng(3)
    truth = np.zeros((40, 500), np.uint8)
    truth[:, :60] = GRASPED
    truth[10:, 100:180] = IN  # balls in the mug from frame 10
    labels = truth.copy()
    spurious = rng.random(labels.shape) < 0.03  # 3 % of all labels turned into other contacts
    labels[spurious] = rng.choice([ON, UNDER], size=int(spurious.sum()))
    filtered, dominant = single_task(labels)
    assert dominant == IN
    assert not np.isin(filtered, [ON, UNDER]).any()
    kept = filtered[labels == IN]
    assert np.all(kept == IN)  # the dominant type and grasped survive untouched
    assert np.array_equal(filtered == GRASPED, labels == GRASPED)
    precision = lambda L, k: ((L == k) & (truth == k)).sum() / max((L != NONE).sum(), 1)  # noqa: E731
    assert precision(filtered, IN) + precision(filtered, GRASPED) > precision(labels, IN) + precision(labels, GRASPED)


def test_single_task_without_object_contacts_changes_nothing():
    labels = np.array([[GRASPED, NONE], [NONE, GRASPED]], np.uint8)
    out, dominant = single_task(labels)
    assert dominant is None and np.array_equal(out, labels)


def test_log_refuses_bad_frames():
    log = TactileLog(np.zeros((2, 3)))
    log.add(1.0, np.array([NONE, NONE]))
    with pytest.raises(PerceptionError, match="not after"):
        log.add(1.0, np.array([NONE, NONE]))
    with pytest.raises(PerceptionError, match="2 points"):
        log.add(2.0, np.array([NONE]))
