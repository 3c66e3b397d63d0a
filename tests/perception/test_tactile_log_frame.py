"""I_t(p) on hand-built frames where each interaction type is unambiguous."""

import numpy as np
import pytest

from core.clusters import euclidean_clusters
from core.errors import PerceptionError
from core.transforms import make_T
from perception.tactile_log import GRASPED, IN, NONE, ON, UNDER, LogParams, label_frame
from perception.tactile_log.relation import Silhouette, relation
from perception.tactile_log.segments import above_support, human_segments

from .tactile_log_scenes import GRAVITY, TABLE_Y, ball, cup, grid, table

CUP_AT = make_T(t=[0.0, TABLE_Y - 0.03, 0.6])  # the cup stands on a 3 cm block on the table


@pytest.fixture(scope="module")
def model():
    return cup()


def frame_cloud(model, *extra):
    """The table, the block under the cup, the posed cup itself, and the extra segments."""
    posed = model + CUP_AT[:3, 3]
    block = grid((-0.05, 0.05), (TABLE_Y - 0.03, TABLE_Y), (0.55, 0.65))
    return np.vstack([table(), block, posed, *extra])


def test_empty_scene_is_none_everywhere(model):
    labels = label_frame(model, CUP_AT, np.vstack([table(), model + CUP_AT[:3, 3]]), GRAVITY)
    assert np.all(labels.types == NONE)


def test_block_below_is_under_on_the_bottom_only(model):
    labels = label_frame(model, CUP_AT, frame_cloud(model), GRAVITY)
    ring = (model[:, 1] > -0.01) & (np.hypot(model[:, 0], model[:, 2]) > 0.035)  # the wall's lowest cm
    assert np.all(labels.types[ring] == UNDER)
    assert set(np.unique(labels.types)) == {NONE, UNDER}  # the floor's centre sees only subtracted block points
    assert np.all(labels.types[model[:, 1] < -0.045] == NONE)  # more than th above the block


def test_ball_in_the_cavity_is_in(model):
    inside = ball(CUP_AT[:3, 3] + [0.0, -0.03, 0.0])
    labels = label_frame(model, CUP_AT, np.vstack([table(), model + CUP_AT[:3, 3], inside]), GRAVITY)
    assert IN in labels.segment_types.values()
    near = np.linalg.norm(model - [0, -0.03, 0], axis=1) < 0.03
    assert np.all(labels.types[near] == IN) and not np.any(labels.types == ON)


def test_lid_on_top_is_on(model):
    lid = grid((-0.05, 0.05), (TABLE_Y - 0.03 - 0.09, TABLE_Y - 0.03 - 0.085), (0.55, 0.65))  # 1 cm above the rim
    labels = label_frame(model, CUP_AT, np.vstack([table(), model + CUP_AT[:3, 3], lid]), GRAVITY)
    rim = model[:, 1] < -0.075
    assert np.all(labels.types[rim] == ON)
    assert not np.any(np.isin(labels.types, [IN, UNDER, GRASPED]))


def test_hand_at_the_side_is_grasped_only_with_keypoints(model):
    hand = grid((0.045, 0.065), (TABLE_Y - 0.03 - 0.07, TABLE_Y - 0.03 - 0.02), (0.58, 0.62))
    cloud = np.vstack([table(), model + CUP_AT[:3, 3], hand])
    keypoints = hand[::40]
    labels = label_frame(model, CUP_AT, cloud, GRAVITY, keypoints)
    side = (model[:, 0] > 0.035) & (np.abs(model[:, 2]) < 0.01) & (model[:, 1] < -0.03) & (model[:, 1] > -0.06)
    assert side.any() and np.all(labels.types[side] == GRASPED)
    without = label_frame(model, CUP_AT, cloud, GRAVITY)  # the same segment with no hand is an object
    assert np.all(without.types[side] == ON)


def test_far_segments_leave_points_untouched(model):
    far = ball(CUP_AT[:3, 3] + [0.15, -0.05, 0.0], radius=0.02)
    labels = label_frame(model, CUP_AT, np.vstack([table(), model + CUP_AT[:3, 3], far]), GRAVITY)
    assert np.all(labels.types == NONE) and len(labels.segment_types) == 1


def test_relation_rules_on_a_box_silhouette():
    box = grid((-0.05, 0.05), (-0.1, 0.0), (-0.05, 0.05), step=0.01)  # heights 0..0.1 m (y down)
    sil = Silhouette.of(box, GRAVITY)
    centroids = np.array([[0, 0.05, 0], [0, 0.005, 0], [0, -0.05, 0], [0, -0.15, 0], [0.2, -0.05, 0]])
    assert relation(centroids, sil).tolist() == [UNDER, UNDER, IN, ON, ON]


def test_support_plane_is_dropped_and_small_segments_are_noise():
    pts = np.vstack([table(), ball([0, TABLE_Y - 0.05, 0.6], n=200)])
    keep = above_support(pts, GRAVITY, 0.006)
    assert keep.sum() == 200
    ids = euclidean_clusters(np.vstack([pts[keep], [[1.0, 1.0, 1.0]]]), 0.015, 8)
    assert set(ids[:200]) == {0} and ids[-1] == -1


def test_a_keypoint_lifted_onto_an_occluder_does_not_name_a_segment():
    hand, other = ball([0, 0, 0.5], n=200), ball([0.1, 0, 0.5], n=200, seed=1)
    pts = np.vstack([hand, other])
    ids = euclidean_clusters(pts, 0.015, 8)
    keypoints = np.vstack([hand[:20], [[0.1, 0.0, 0.47]]])  # one stray keypoint next to the other ball
    assert human_segments(pts, ids, keypoints, 0.015) == {int(ids[0])}
    assert human_segments(pts, ids, keypoints, 0.06) == {int(ids[0]), int(ids[-1])}  # a loose bound would name it


def test_bad_gravity_and_params_are_refused(model):
    with pytest.raises(PerceptionError, match="gravity"):
        label_frame(model, CUP_AT, table(), np.array([0, 2.0, 0]))
    with pytest.raises(PerceptionError, match="LogParams.th"):
        LogParams(th=0)
