"""The PSO tracker recovers a known pose perturbation from a rendered depth image."""

import numpy as np
import pytest

from core.errors import PerceptionError
from core.transforms import make_T
from perception import metrics
from perception.tracking import PSOTracker
from scipy.spatial.transform import Rotation

from .tactile_log_scenes import grid

K = np.array([[460.0, 0, 159.5], [0, 460.0, 119.5], [0, 0, 1]])
H, W = 240, 320


def render(points: np.ndarray) -> np.ndarray:
    """Depth image (m) of dense camera-frame points by a z-buffer, a wall 0.9 m behind."""
    depth = np.full((H, W), 0.9)
    u = np.round(K[0, 0] * points[:, 0] / points[:, 2] + K[0, 2]).astype(int)
    v = np.round(K[1, 1] * points[:, 1] / points[:, 2] + K[1, 2]).astype(int)
    ok = (u >= 0) & (u < W) & (v >= 0) & (v < H)
    np.minimum.at(depth, (v[ok], u[ok]), points[ok, 2])
    return depth


def l_block(step: float) -> np.ndarray:
    """An L-shaped block (no symmetry): a 12x4x4 cm bar and a 4x8x4 cm leg (object frame, m)."""
    return np.vstack([grid((-0.06, 0.06), (-0.02, 0.02), (-0.02, 0.02), step),
                      grid((0.02, 0.06), (0.02, 0.08), (-0.02, 0.02), step)])


@pytest.fixture(scope="module")
def object_model():
    return l_block(0.003)


@pytest.fixture(scope="module")
def surface():
    return l_block(0.0008)  # dense enough to leave no holes at 0.5 m


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_pso_recovers_a_perturbed_pose(object_model, surface, seed):
    rng = np.random.default_rng(seed)
    T_true = make_T(Rotation.from_euler("xyz", [0.4, -0.3, 0.2]).as_matrix(), [0.01, -0.01, 0.5])
    dense = surface @ T_true[:3, :3].T + T_true[:3, 3]
    depth = render(dense) + rng.normal(0, 0.001, (H, W))
    axis = rng.normal(size=3)
    offset = make_T(Rotation.from_rotvec(0.08 * axis / np.linalg.norm(axis)).as_matrix(),
                    rng.uniform(-0.015, 0.015, 3))
    T_start = T_true @ offset  # about the object origin: about 1.5-2 cm ADD
    model = object_model[rng.permutation(len(object_model))[:800]]
    tracker = PSOTracker(model, K, T_start, seed=seed)
    tracker.step(depth, first=True)
    before = metrics.add(T_start, T_true, model)
    T = T_start
    for _ in range(3):  # the object stands still; a few frames let the swarm settle
        T = tracker.step(depth).T_camera_object
    assert before > 0.01
    assert metrics.add(T, T_true, model) < 0.003


def test_tracker_refuses_a_bad_model_or_pose():
    with pytest.raises(PerceptionError, match="N >= 10"):
        PSOTracker(np.zeros((3, 3)), K, np.eye(4))
    with pytest.raises(PerceptionError, match="rigid"):
        PSOTracker(np.zeros((20, 3)), K, np.diag([2.0, 1, 1, 1]))
