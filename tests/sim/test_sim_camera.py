"""The ray-casting camera: the ideal model, then every Azure Kinect effect against an ideal
capture of the same view (small images keep it quick)."""

import numpy as np
import pytest

from core.transforms import look_at
from perception.cloud import depth_to_cloud
from sim_fakes.world import SEMANTIC_CLASSES, SimCamera, SimClock
from tests.sim_helpers import box_object, world_with

BOX = (0.2, 0.2, 0.1)
CAMERA_HEIGHT = 0.7  # the box top is 0.6 m from the camera
SIZE = 160  # pixels: the shipped 512 x 512 intrinsics scaled down


def _small(sim_config):
    cam = sim_config.camera
    k = SIZE / cam.intrinsics.width
    intr = cam.intrinsics.model_copy(update={"width": SIZE, "height": SIZE, "fx": cam.intrinsics.fx * k,
                                             "fy": cam.intrinsics.fy * k, "cx": SIZE / 2 - 0.5, "cy": SIZE / 2 - 0.5})
    return cam.model_copy(update={"intrinsics": intr})


def _camera(sim_config, world, seed=0, *, ideal=False, look=(0.0, 0.0, 0.0), eye=(0.0, 0.0, CAMERA_HEIGHT), **effects):
    T = look_at(np.asarray(eye, float), look, up=(0.0, 1.0, 0.0))
    fx = sim_config.simulation.camera_effects.model_copy(update={"ideal": ideal, **effects})
    cam = SimCamera(_small(sim_config), world, lambda: T, sim_config.simulation.depth_noise, SimClock(), seed=seed,
                    effects=fx)
    cam.connect()
    return cam


def _centre_patch(image, half):
    h, w = image.shape[:2]
    return image[h // 2 - half:h // 2 + half, w // 2 - half:w // 2 + half]


def _world_points(cam, frame, distortion=True):
    intr = cam.intrinsics()
    pts, _, pix = depth_to_cloud(frame.depth, intr.K(), frame.depth_scale,
                                 distortion=intr.distortion if distortion else None)
    T = cam.pose_source()
    return pts @ T[:3, :3].T + T[:3, 3], pix


def test_ideal_box_at_known_distance_reads_back_within_noise(sim_config):
    cam = _camera(sim_config, world_with(box_object("box", BOX, (0.0, 0.0))), ideal=True)
    frame = cam.capture()
    expected = CAMERA_HEIGHT - BOX[2]
    half = int(0.8 * (BOX[0] / 2) * cam.intrinsics().fx / expected)
    z = _centre_patch(frame.depth_m(), half).ravel()
    noise = sim_config.simulation.depth_noise
    sigma = noise.sigma_0_m + noise.k_per_m * expected ** 2
    assert np.all(z > 0)
    assert abs(z.mean() - expected) < 4 * sigma / np.sqrt(z.size) + 0.0005
    assert 0.7 * sigma < z.std() < 1.4 * sigma


def test_real_depth_is_biased_and_noisier_within_the_published_bounds(sim_config):
    world = world_with(box_object("box", BOX, (0.0, 0.0), colour=(0.2, 0.2, 0.2)))  # dark: noisier
    expected = CAMERA_HEIGHT - BOX[2]
    means, stds = [], []
    for seed in range(6):
        z = _centre_patch(_camera(sim_config, world, seed).capture().depth_m(), 12).ravel()
        means.append(z.mean() - expected)
        stds.append(z.std())
    ideal = _centre_patch(_camera(sim_config, world, 0, ideal=True).capture().depth_m(), 12).ravel().std()
    assert np.min(stds) > 1.3 * ideal  # dark surface: more noise than the ideal model
    assert np.ptp(means) > 0.001  # a systematic offset that changes per capture
    assert np.max(np.abs(means)) < 0.011 + 0.001 * expected  # Azure Kinect: < 11 mm + 0.1 % of distance


def test_flying_pixels_at_depth_edges_only_with_effects(sim_config):
    world = world_with(box_object("box", BOX, (0.0, 0.0)))
    counts = {}
    for ideal in (True, False):
        cam = _camera(sim_config, world, ideal=ideal, edge_invalidation=0.0)
        pts, _ = _world_points(cam, cam.capture())
        sdf, _ = world.signed_distance(pts)
        counts[ideal] = int((np.abs(sdf) > 0.01).sum())
    assert counts[True] == 0
    assert counts[False] > 20


def test_edge_invalidation_drops_mixed_pixels(sim_config):
    world = world_with(box_object("box", BOX, (0.0, 0.0)))
    kept = _camera(sim_config, world, edge_invalidation=0.0).capture().depth
    filtered = _camera(sim_config, world, edge_invalidation=1.0).capture().depth
    assert ((kept > 0) & (filtered == 0)).sum() > 20
    pts, _ = _world_points(_camera(sim_config, world, edge_invalidation=1.0),
                           _camera(sim_config, world, edge_invalidation=1.0).capture())
    assert (np.abs(world.signed_distance(pts)[0]) > 0.02).sum() == 0


def test_illumination_mask_blanks_the_corners(sim_config):
    world = world_with(box_object("floor", (4.0, 4.0, 0.01), (0.0, 0.0)), table=False)  # fills the view
    real, ideal = _camera(sim_config, world).capture().depth, _camera(sim_config, world, ideal=True).capture().depth
    assert np.all(real[:5, :5] == 0) and np.all(ideal[:5, :5] > 0)
    assert np.all(real[SIZE // 2 - 5:SIZE // 2 + 5, SIZE // 2 - 5:SIZE // 2 + 5] > 0)


def test_cloud_needs_the_lens_distortion(sim_config):
    cam = _camera(sim_config, world_with(), ideal=True, eye=(0.0, -0.45, 0.5))  # oblique: pixel errors move z
    frame = cam.capture()
    with_d, _ = _world_points(cam, frame, distortion=True)
    without, _ = _world_points(cam, frame, distortion=False)
    assert np.percentile(np.abs(with_d[:, 2]), 95) < 0.006  # the table top at z = 0 within noise
    assert np.percentile(np.abs(without[:, 2]), 95) > 0.01  # ignoring the lens bends the table


def test_glass_returns_background_and_holes_not_only_holes(sim_config):
    world = world_with(box_object("glass", BOX, (0.0, 0.0), material="transparent"))
    cam = _camera(sim_config, world)
    frame = cam.capture()
    on_glass = cam.last_truth.instance == 2
    depth = frame.depth_m()[on_glass]
    assert (depth == 0).mean() > 0.2  # holes
    assert (np.abs(depth - CAMERA_HEIGHT) < 0.02).mean() > 0.2  # the table behind the glass
    assert np.all(cam.last_truth.semantic[on_glass] == SEMANTIC_CLASSES.index("box"))
    ideal = _camera(sim_config, world, ideal=True).capture().depth[on_glass]
    assert np.all(ideal == 0)


def test_specular_loses_and_corrupts_depth_against_an_ideal_view(sim_config):
    world = world_with(box_object("tin", BOX, (0.0, 0.0), material="specular"))
    cam = _camera(sim_config, world, seed=3)
    real = cam.capture().depth_m()
    on_tin = cam.last_truth.instance == 2
    ideal = _camera(sim_config, world, seed=3, ideal=True, look=(0.0, 0.0, 0.0)).capture().depth_m()
    reference = CAMERA_HEIGHT - BOX[2]
    lost = (real[on_tin] == 0) & (np.abs(ideal[on_tin] - reference) < 0.01)
    wrong = (real[on_tin] > 0) & (real[on_tin] - reference > 0.01)
    assert lost.mean() > 0.02  # the highlight cone and the dropout discs
    assert wrong.sum() > 10  # multipath: wrong depth, not only holes
    dull = _camera(sim_config, world_with(box_object("box", BOX, (0.0, 0.0))), seed=3).capture().depth_m()
    assert (dull[on_tin] == 0).mean() < lost.mean() / 3  # the same box, opaque, keeps its depth


def test_same_seed_same_frame(sim_config):
    world = world_with(box_object("box", BOX, (0.0, 0.0)))
    a, b = _camera(sim_config, world, seed=5).capture(), _camera(sim_config, world, seed=5).capture()
    np.testing.assert_array_equal(a.depth, b.depth)
    np.testing.assert_array_equal(a.colour, b.colour)


def test_capture_requires_connection(sim_config):
    from core.errors import DeviceNotConnectedError

    cam = _camera(sim_config, world_with())
    cam.close()
    with pytest.raises(DeviceNotConnectedError):
        cam.capture()
