"""The synthetic tactile-log dataset: scripted demonstrations rendered by the sim camera and
written in the layout of ``cell camera record`` (docs/cameras.md), plus side files.

Each demonstration is one recording directory ``DIR/<demo>/`` holding, next to the
recording's ``index.json``, ``intrinsics.json``, ``colour/`` and ``depth/``:

- ``model.ply``: the tool's mesh in its object frame (m);
- ``first_pose.json``: ``T_camera_object`` of frame 0 and ``gravity_camera`` (unit, camera frame);
- ``keypoints.json``: per frame an OpenPose-style object with the hand's 21 keypoints (px);
- ``truth.npz``: ``model_points`` (N,3), ``types`` (T,N) ground truth, ``T_camera_object`` (T,4,4);
- ``demo.json``: the script's actors and the type each declares.
"""

import json
from pathlib import Path

import numpy as np

from config.schema import CameraConfig, Intrinsics
from config.simulation_models import DepthNoise
from core.transforms import apply, invert
from drivers.camera import RecordingWriter
from perception.keypoints import openpose_frame, project_points
from perception.tactile_log.types import TYPE_NAMES
from sim_fakes.demos.scripts import DEMOS, DemoScript
from sim_fakes.demos.truth import actor_objects, ground_truth_types
from sim_fakes.world import SimCamera, SimClock, World, table_object
from sim_fakes.world.mesh_builders import sample_surface

# A RealSense-like 480x360 view; our own noise settings (the sim camera's model, a bit noisier than
# the cell's Azure Kinect default, no specular materials in these scenes).
DEMO_INTRINSICS = Intrinsics(width=480, height=360, fx=460.0, fy=460.0, cx=239.5, cy=179.5)
DEMO_NOISE = DepthNoise(sigma_0_m=0.0015, k_per_m=0.002, max_incidence_rad=1.35, specular_dropout_patches=0)
MODEL_POINTS = 1500
KEYPOINT_NOISE_PX = 2.0
GRAVITY_WORLD = np.array([0.0, 0.0, -1.0])


def _camera(world: World, clock: SimClock, seed: int) -> SimCamera:
    config = CameraConfig(kind="sim", intrinsics=DEMO_INTRINSICS, depth_min_m=0.2, depth_max_m=3.0, fps=10.0)
    # no pose source: the demo camera is static and rendered with render(T_world_camera)
    return SimCamera(config, world, lambda: None, DEMO_NOISE, clock, seed=seed)


def write_mesh_ply(path: Path, parts) -> Path:
    """The union of ``parts`` as one triangle mesh PLY (object frame, m)."""
    import open3d as o3d

    verts, tris, base = [], [], 0
    for p in parts:
        verts.append(p.vertices)
        tris.append(p.triangles + base)
        base += len(p.vertices)
    mesh = o3d.geometry.TriangleMesh(o3d.utility.Vector3dVector(np.vstack(verts)),
                                     o3d.utility.Vector3iVector(np.vstack(tris).astype(np.int32)))
    o3d.io.write_triangle_mesh(str(path), mesh, write_ascii=False)
    return Path(path)


def write_demo(script: DemoScript, out_dir: Path, seed: int) -> Path:
    """Render and write one demonstration as a recording directory with its side files."""
    out_dir = Path(out_dir)
    rng = np.random.default_rng(seed)
    objects = [table_object((1.2, 0.9), 0.03)] + actor_objects(script)
    world = World(objects, seed=seed)
    clock = SimClock()
    camera = _camera(world, clock, seed)
    T_cw = invert(script.T_world_camera)
    K = DEMO_INTRINSICS.K()
    frames_kp, poses = [], []
    with RecordingWriter(out_dir, DEMO_INTRINSICS, 1000.0, device="simulated camera (tactile-log demo)") as writer:
        for t in range(script.frames):
            for actor in script.actors:
                world.set_pose(actor.name, actor.poses[t])
            clock.advance(1.0 / script.fps)
            frame, _ = camera.render(script.T_world_camera)
            writer.add(frame)
            poses.append(T_cw @ script.tool.poses[t])
            frames_kp.append(_keypoints(script, t, T_cw, K, rng))
    model, _ = sample_surface(script.tool.shape.parts, MODEL_POINTS, rng)
    np.savez_compressed(out_dir / "truth.npz", model_points=model, types=ground_truth_types(script, model),
                        T_camera_object=np.array(poses), type_names=np.array(TYPE_NAMES))
    write_mesh_ply(out_dir / "model.ply", script.tool.shape.parts)
    (out_dir / "first_pose.json").write_text(json.dumps({
        "T_camera_object": poses[0].tolist(), "gravity_camera": (T_cw[:3, :3] @ GRAVITY_WORLD).tolist()}, indent=1))
    (out_dir / "keypoints.json").write_text(json.dumps({"frames": frames_kp}))
    (out_dir / "demo.json").write_text(json.dumps({
        "demo": script.name, "seed": seed, "tool": script.tool.name, "fps": script.fps,
        "actors": {a.name: None if a.relation is None else TYPE_NAMES[a.relation] for a in script.actors}}, indent=1))
    return out_dir


def _keypoints(script: DemoScript, t: int, T_cw: np.ndarray, K: np.ndarray, rng) -> dict:
    """The hand's keypoints in frame t as OpenPose would give them: projected, 2 px noise, in view only."""
    hand = next(a for a in script.actors if a.name == "hand")
    pts = apply(T_cw @ hand.poses[t], script.hand_keypoints)
    if np.any(pts[:, 2] <= 0.05):
        return openpose_frame(np.zeros((0, 2)))
    px = project_points(pts, K) + rng.normal(0, KEYPOINT_NOISE_PX, (len(pts), 2))
    inside = (px[:, 0] >= 0) & (px[:, 0] < DEMO_INTRINSICS.width) & (px[:, 1] >= 0) & (px[:, 1] < DEMO_INTRINSICS.height)
    return openpose_frame(px[inside])


def generate_dataset(out_dir: Path, seed: int, demos=None, frames: int = 24) -> list[Path]:
    """Write every demonstration (or the named ones) under ``out_dir``; deterministic in ``seed``."""
    names = list(DEMOS) if demos is None else list(demos)
    unknown = [d for d in names if d not in DEMOS]
    if unknown:
        raise ValueError(f"unknown demonstrations {unknown}; available: {', '.join(DEMOS)}")
    out = []
    for name in names:
        rng = np.random.default_rng([seed, list(DEMOS).index(name)])  # a demo's scene does not depend on the others
        script = DEMOS[name](rng, frames)
        out.append(write_demo(script, Path(out_dir) / name, int(rng.integers(2**31))))
    return out
