"""The ray-casting camera: depth within its noise model, materials, masks."""

import numpy as np
import pytest

from core.transforms import look_at
from perception.cloud import depth_to_cloud
from sim_fakes.world import SEMANTIC_CLASSES, SimCamera, SimClock
from tests.sim_helpers import box_object, world_with

BOX = (0.2, 0.2, 0.1)
CAMERA_HEIGHT = 0.7  # the box top is 0.6 m from the camera


def _camera(sim_config, world, seed=0):
    eye = np.array([0.0, 0.0, CAMERA_HEIGHT])
    T = look_at(eye, [0.0, 0.0, 0.0], up=(0.0, 1.0, 0.0))
    cam = SimCamera(sim_config.camera, world, lambda: T, sim_config.simulation.depth_noise, SimClock(), seed=seed)
    cam.connect()
    return cam


def _centre_patch(image, half=40):
    h, w = image.shape[:2]
    return image[h // 2 - half:h // 2 + half, w // 2 - half:w // 2 + half]


def test_box_at_known_distance_reads_back_within_noise(sim_config):
    cam = _camera(sim_config, world_with(box_object("box", BOX, (0.0, 0.0))))
    frame = cam.capture()
    expected = CAMERA_HEIGHT - BOX[2]
    half = int(0.8 * (BOX[0] / 2) * cam.intrinsics().fx / expected)  # pixels well inside the box top
    z = _centre_patch(frame.depth_m(), half).ravel()
    noise = sim_config.simulation.depth_noise
    sigma = noise.sigma_0_m + noise.k_per_m * expected ** 2
    assert np.all(z > 0)
    assert abs(z.mean() - expected) < 4 * sigma / np.sqrt(z.size) + 0.0005  # + 1 mm quantisation bias bound
    assert 0.7 * sigma < z.std() < 1.4 * sigma


def test_cloud_of_box_top_lies_at_its_height(sim_config):
    cam = _camera(sim_config, world_with(box_object("box", BOX, (0.0, 0.0))))
    frame = cam.capture()
    intr = cam.intrinsics()
    pts, _, pix = depth_to_cloud(frame.depth, intr.K(), frame.depth_scale)
    on_box = cam.last_truth.instance[pix[:, 0], pix[:, 1]] == 2
    world_pts = pts[on_box] @ cam.pose_source()[:3, :3].T + cam.pose_source()[:3, 3]
    assert abs(np.median(world_pts[:, 2]) - BOX[2]) < 0.002


def test_transparent_object_absent_from_depth_present_in_masks(sim_config):
    cam = _camera(sim_config, world_with(box_object("glass", BOX, (0.0, 0.0), material="transparent")))
    frame = cam.capture()
    truth = cam.last_truth
    on_glass = truth.instance == 2
    assert on_glass.sum() > 1000
    assert np.all(frame.depth[on_glass] == 0)
    assert np.all(truth.semantic[on_glass] == SEMANTIC_CLASSES.index("box"))
    assert np.all(frame.depth[truth.instance == 1] > 0)  # the table around it still reads


def test_specular_object_loses_patches(sim_config):
    cam = _camera(sim_config, world_with(box_object("tin", BOX, (0.0, 0.0), material="specular")))
    frame = cam.capture()
    on_tin = cam.last_truth.instance == 2
    lost = (frame.depth[on_tin] == 0).mean()
    assert 0.02 < lost < 0.9  # head-on highlight and random patches, but not all of it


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
