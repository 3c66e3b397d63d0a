"""The synthetic tactile-log dataset: deterministic, in the recording layout, with geometric ground truth."""

import json

import numpy as np
import pytest

from core.transforms import apply, invert
from drivers.camera import Recording
from perception.tactile_log import GRASPED, IN, NONE, ON, UNDER
from sim_fakes.demos import DEMOS, TOOLS, generate_dataset, ground_truth_types, make_tool
from sim_fakes.world.mesh_builders import sample_surface, shape_volume


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    root = tmp_path_factory.mktemp("demos")
    return generate_dataset(root / "a", 5, ["hammer_strike"], frames=3)[0], root


def test_every_tool_is_a_closed_outward_mesh():
    rng = np.random.default_rng(0)
    for tool in TOOLS:
        shape = make_tool(tool, rng)
        assert all(len(p.triangles) for p in shape.parts) and shape_volume(shape.parts) > 0, tool


def test_dataset_is_a_recording_with_side_files(dataset):
    path, _ = dataset
    rec = Recording.open(path)
    assert len(rec.frames) == 3 and rec.intrinsics.width == 480
    truth = np.load(path / "truth.npz")
    first = json.loads((path / "first_pose.json").read_text())
    np.testing.assert_allclose(first["T_camera_object"], truth["T_camera_object"][0])
    assert np.isclose(np.linalg.norm(first["gravity_camera"]), 1.0)
    assert truth["types"].shape == (3, len(truth["model_points"]))
    assert len(json.loads((path / "keypoints.json").read_text())["frames"]) == 3
    assert json.loads((path / "demo.json").read_text())["actors"] == {"hammer": None, "hand": "grasped",
                                                                      "block": "under"}
    assert (path / "model.ply").stat().st_size > 500
    depth = rec.load(0).depth
    assert (depth > 0).mean() > 0.9  # the table fills the view


def test_same_seed_same_dataset(dataset):
    path, root = dataset
    again = generate_dataset(root / "b", 5, ["hammer_strike"], frames=3)[0]
    a, b = json.loads((path / "index.json").read_text()), json.loads((again / "index.json").read_text())
    assert [f["depth_crc32"] for f in a["frames"]] == [f["depth_crc32"] for f in b["frames"]]
    np.testing.assert_array_equal(np.load(path / "truth.npz")["types"], np.load(again / "truth.npz")["types"])


def test_ground_truth_follows_the_scripted_geometry():
    script = DEMOS["hammer_strike"](np.random.default_rng(2), 24)
    model, _ = sample_surface(script.tool.shape.parts, 800, np.random.default_rng(0))
    types = ground_truth_types(script, model)
    block = script.actors[2]
    heights = [apply(script.tool.poses[t], model)[:, 2].min() - block.shape.bounds()[1][2] for t in range(24)]
    strike = int(np.argmin(heights))
    face = model[:, 2] < 0.003  # the striking face of the head
    assert np.all(types[strike][face] == UNDER)
    hand_world = script.actors[1].poses[strike][:3, 3]
    grip = np.linalg.norm(apply(script.tool.poses[strike], model) - hand_world, axis=1) < 0.015
    assert grip.any() and np.all(types[strike][grip] == GRASPED)
    assert set(np.unique(types)) <= {NONE, GRASPED, UNDER}
    lifted = int(np.argmax(heights))
    assert heights[lifted] > 0.05 and not np.any(types[lifted] == UNDER)


@pytest.mark.parametrize("name, declared", [("mug_pour", IN), ("tray_receives_bowl", ON), ("bowl_on_tray", UNDER)])
def test_each_demo_declares_its_contact(name, declared):
    script = DEMOS[name](np.random.default_rng(0), 24)
    model, _ = sample_surface(script.tool.shape.parts, 600, np.random.default_rng(0))
    types = ground_truth_types(script, model)
    assert (types[-1] == declared).sum() > 10  # at the end the contact is made
    assert set(np.unique(types)) <= {NONE, GRASPED, declared}
    camera_to_tool = invert(script.T_world_camera) @ script.tool.poses[0]
    assert camera_to_tool[2, 3] > 0.3  # the tool is in front of the camera
