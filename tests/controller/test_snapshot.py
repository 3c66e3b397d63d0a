"""`cell sim snapshot` end to end on the simulated cell."""

import json

import cv2
import numpy as np
import open3d as o3d
import pytest

from controller.cli import main
from sim_fakes.world import World, generate_scene

FILES = ("colour.png", "depth.png", "cloud.ply", "contacts.ply", "scene.json", "topview.png", "instance_mask.png")


@pytest.fixture(scope="module")
def snapshot_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("snap") / "seed5"
    assert main(["sim", "snapshot", "--seed", "5", "--out", str(out)]) == 0
    return out


def test_writes_every_file(snapshot_dir):
    for name in FILES:
        assert (snapshot_dir / name).stat().st_size > 0, name
    assert not snapshot_dir.with_name("seed5.partial").exists()


def test_images_match_the_camera(snapshot_dir, sim_config):
    intr = sim_config.camera.intrinsics
    colour = cv2.imread(str(snapshot_dir / "colour.png"))
    depth = cv2.imread(str(snapshot_dir / "depth.png"), cv2.IMREAD_UNCHANGED)
    assert colour.shape == (intr.height, intr.width, 3)
    assert depth.dtype == np.uint16 and depth.shape == (intr.height, intr.width)
    assert (depth > 0).mean() > 0.3


def _world_from(sim_config, scene) -> World:
    world = generate_scene(sim_config.simulation, sim_config.geometry.table, seed=scene["seed"])
    for record, obj in zip(scene["objects"], world.objects):
        np.testing.assert_allclose(obj.T_world_object, record["T_world_object"])
    return world


def test_planning_kinematics_are_the_simulated_arms(sim_config):
    """The envelope's model (SafeArm.model, which the touch is planned and checked with) is the
    configured UR model (the simulated UR5e), not the CB3 UR5: 56 mm apart in tool height at home."""
    from controller.assembly import sim_arms
    from sim_fakes.world import SimCell

    with SimCell(sim_config, 5) as cell:
        ur5, _ = sim_arms(cell)
        q = cell.ur5.joint_state().q
    np.testing.assert_allclose(ur5.model.fk(q), cell.ur5.model.fk(q), atol=1e-9)


def test_scene_json_holds_ground_truth(snapshot_dir, sim_config):
    scene = json.loads((snapshot_dir / "scene.json").read_text())
    target = [o for o in scene["objects"] if o["role"] == "target"]
    assert len(target) == 1 and target[0]["category"] in ("bottle", "cup", "mug", "wine_glass",
                                                            "spray_bottle", "detergent_bottle")
    assert {"name", "category", "material", "scale", "params", "T_world_object"} <= set(target[0])
    assert scene["touch"]["contacted"] is True
    _world_from(sim_config, scene)  # the same seed rebuilds the same poses


def _pixels_in_world(snapshot_dir, scene):
    """World points of every valid depth pixel with the instance id it shows (from the recorded camera)."""
    from config.schema import Intrinsics
    from perception.cloud import depth_to_cloud

    depth = cv2.imread(str(snapshot_dir / "depth.png"), cv2.IMREAD_UNCHANGED)
    ids = cv2.imread(str(snapshot_dir / "instance_mask.png"), cv2.IMREAD_UNCHANGED)
    intr = Intrinsics(**scene["camera"]["intrinsics"])
    pts, _, pix = depth_to_cloud(depth, intr.K(), scene["camera"]["depth_scale"], distortion=intr.distortion)
    T = np.array(scene["camera"]["T_world_camera"])
    return pts @ T[:3, :3].T + T[:3, 3], ids[pix[:, 0], pix[:, 1]]


def test_cloud_lies_on_each_object_it_shows(snapshot_dir, sim_config):
    scene = json.loads((snapshot_dir / "scene.json").read_text())
    world = _world_from(sim_config, scene)
    points, ids = _pixels_in_world(snapshot_dir, scene)
    checked = 0
    for index, obj in enumerate(world.objects):
        mine = points[ids == index + 1]
        if len(mine) < 300 or obj.material == "transparent":  # glass reads what lies behind it
            continue
        sample = mine[np.random.default_rng(index).choice(len(mine), min(len(mine), 1500), replace=False)]
        assert np.median(np.abs(obj.signed_distance(sample))) < 0.004, obj.name  # per object, not the table's 90 %
        checked += 1
    assert checked >= 4


def test_contacts_lie_on_the_target(snapshot_dir, sim_config):
    scene = json.loads((snapshot_dir / "scene.json").read_text())
    world = _world_from(sim_config, scene)
    for record, obj in zip(scene["objects_after_touch"], world.objects):  # the touch may have pushed it
        world.set_pose(obj.name, np.array(record["T_world_object"]))
    contacts = o3d.io.read_point_cloud(str(snapshot_dir / "contacts.ply"))
    points = np.asarray(contacts.points)
    assert len(points) >= 1  # a light target slides under the press, so the patch stays small
    assert np.abs(world.target.signed_distance(points)).max() < 0.003
    assert len(contacts.normals) == len(points)


def test_unbuildable_scene_says_why(tmp_path, capsys):
    import yaml

    from config.loader import read_yaml, shipped_path

    data = read_yaml(shipped_path("sim"))
    data["simulation"]["clutter_count"] = 40
    data["simulation"]["placement_region"] = {"min": [-0.1, -0.1, 0.0], "max": [0.1, 0.1, 0.5]}
    cfg = tmp_path / "crowded.yaml"
    cfg.write_text(yaml.safe_dump(data))
    assert main(["sim", "snapshot", "--config", str(cfg), "--seed", "2", "--out", str(tmp_path / "s")]) == 1
    err = capsys.readouterr().err
    assert "seed 2: the scene cannot be built" in err and "simulation." in err  # names the field to change
    assert not (tmp_path / "s").exists()


def test_run_on_replayed_camera_frames(tmp_path, sim_config):
    recording, run = tmp_path / "rec", tmp_path / "run"
    assert main(["camera", "record", "--sim", "--seed", "6", "--seconds", "0.05", "--out", str(recording)]) == 0
    assert main(["sim", "snapshot", "--seed", "6", "--camera-replay", str(recording), "--out", str(run)]) == 0
    scene = json.loads((run / "scene.json").read_text())
    world = _world_from(sim_config, scene)
    points = np.asarray(o3d.io.read_point_cloud(str(run / "cloud.ply")).points)
    sdf, _ = world.signed_distance(points[np.random.default_rng(1).choice(len(points), 2000, replace=False)])
    assert np.median(np.abs(sdf)) < 0.003  # the recorded flange pose puts the replayed cloud on the objects
    assert not (run / "instance_mask.png").exists()  # a recording has no ground-truth masks
