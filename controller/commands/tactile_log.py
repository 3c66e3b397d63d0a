"""``cell tactile-log RECORDING --model MESH [--keypoints FILE] [--out DIR]``: the tactile log of a recording.

RECORDING is a directory in the layout of ``cell camera record`` (docs/cameras.md). The
object's first-frame pose ``T_camera_object`` comes from ``--first-pose FILE`` or the
recording's own ``first_pose.json`` (JSON ``{"T_camera_object": 4x4, "gravity_camera": [3]}``);
gravity from that file, ``--gravity``, or the recorded Panda flange pose with the config's
camera mount. ``--sim-target`` takes the model and first pose from the simulated cell's
target instead (for recordings made by ``cell camera record --sim``, same config and seed).
Writes ``tactile_log.ply`` (coloured, single-task assumption), ``tactile_log.npz``,
``tactile_log_strip.png`` and ``summary.json`` to ``--out`` (docs/tactile_log.md).
"""

import json
import sys
from pathlib import Path

import numpy as np

from core.errors import ConfigError
from core.transforms import invert

FIRST_POSE = "first_pose.json"
STRIP_FRAMES = 6
SURFACE_POINTS = 8000  # dense sampling of the mesh for the model subtraction


def register(subparsers) -> None:
    p = subparsers.add_parser("tactile-log", help="object-centric interaction log of an RGB-D recording")
    p.add_argument("recording", help="recording directory (cell camera record)")
    p.add_argument("--model", default=None, help="the object's mesh (.ply/.obj/.stl, object frame, m)")
    p.add_argument("--keypoints", default=None, help="hand keypoints: OpenPose JSON list or directory")
    p.add_argument("--out", default=None, help="output directory (default: RECORDING/tactile_log)")
    p.add_argument("--first-pose", default=None, help=f"JSON with T_camera_object (default: RECORDING/{FIRST_POSE})")
    p.add_argument("--gravity", type=float, nargs=3, default=None, metavar=("GX", "GY", "GZ"),
                   help="gravity direction in the camera frame (default: first-pose file or flange pose)")
    p.add_argument("--sim-target", action="store_true",
                   help="model and first pose from the simulated cell's target (recordings of cell camera record --sim)")
    p.add_argument("--config", default=None, help="config file (default: shipped sim.yaml)")
    p.add_argument("--seed", type=int, default=None, help="scene seed with --sim-target (default: simulation.seed)")
    p.add_argument("--points", type=int, default=1500, help="model points sampled from the mesh")
    p.set_defaults(func=cmd_tactile_log)


class ProgressBar:
    """A one-line text progress bar on stderr."""

    def __init__(self, total: int, label: str = "frames", stream=None, width: int = 30):
        self.total, self.label, self.width = max(1, total), label, width
        self.stream = stream or sys.stderr  # looked up now: tests and callers may swap sys.stderr

    def __call__(self, i: int) -> None:
        done = i + 1
        fill = round(self.width * done / self.total)
        end = "\n" if done >= self.total else ""
        self.stream.write(f"\r[{'#' * fill}{'.' * (self.width - fill)}] {done}/{self.total} {self.label}{end}")
        self.stream.flush()


def read_first_pose(path: Path) -> tuple[np.ndarray, np.ndarray | None]:
    """(T_camera_object, gravity_camera or None) from a first-pose JSON file."""
    if not path.is_file():
        raise ConfigError(f"no first pose: {path} does not exist; give --first-pose FILE with "
                          "{\"T_camera_object\": [[...4x4...]]} or --sim-target for a simulated recording")
    try:
        data = json.loads(path.read_text())
        T = np.asarray(data["T_camera_object"], float).reshape(4, 4)
        g = data.get("gravity_camera")
        return T, None if g is None else np.asarray(g, float).reshape(3)
    except (KeyError, TypeError, ValueError) as exc:
        raise ConfigError(f"{path}: T_camera_object must be a 4x4 list of numbers ({exc})") from exc


def unit_gravity(g, where: str) -> np.ndarray:
    g = np.asarray(g, float)
    n = float(np.linalg.norm(g))
    if not np.isfinite(n) or n < 1e-9:
        raise ConfigError(f"{where}: gravity {g.tolist()} has no direction; give a non-zero vector")
    return g / n


def flange_gravity(config, T_base_flange: np.ndarray) -> np.ndarray:
    """Gravity in the camera frame from a recorded Panda flange pose and the config's mounts."""
    T_world_camera = config.geometry.T_world_panda_base.matrix() @ T_base_flange @ config.panda.T_flange_camera.matrix()
    return T_world_camera[:3, :3].T @ np.array([0.0, 0.0, -1.0])


def pinhole_frame(rec, i: int):
    """Frame ``i`` of a Recording as (depth raw, colour) with the lens distortion removed: the tracker
    and the overlays project through the pinhole ``K`` (perception.undistort)."""
    from perception.undistort import undistorter

    frame = rec.load(i)
    lens = undistorter(rec.intrinsics.K(), rec.intrinsics.distortion, frame.depth.shape)
    if lens is None:
        return frame.depth, frame.colour
    return lens.depth(frame.depth), None if frame.colour is None else lens.colour(frame.colour)


def recording_inputs(rec, gravity, keypoints=None, config=None):
    """FrameInputs of every frame of a Recording (lens distortion removed); ``gravity`` fixed, or None to
    use each flange pose."""
    from perception.tactile_log import FrameInput

    if keypoints is not None and len(keypoints) != len(rec.frames):
        raise ConfigError(f"the keypoints hold {len(keypoints)} frames, the recording {len(rec.frames)}; "
                          "give the keypoints of this recording")
    for i, entry in enumerate(rec.frames):
        depth, colour = pinhole_frame(rec, i)
        if gravity is not None:
            g = gravity
        elif entry.T_base_flange is not None and config is not None:
            g = flange_gravity(config, entry.T_base_flange)
        else:
            raise ConfigError(f"frame {i} of {rec.path} has no flange pose to take gravity from; give --gravity "
                              "GX GY GZ (camera frame) or gravity_camera in the first-pose file")
        yield FrameInput(entry.t_ns * 1e-9, depth.astype(np.float64) / rec.depth_scale, g, colour,
                         None if keypoints is None else keypoints[i])


def run_recording(path: Path, model: np.ndarray, T_first: np.ndarray, gravity, *, keypoints=None, config=None,
                  seed: int = 0, progress: bool = False, surface: np.ndarray | None = None):
    """(LogRun, Recording): the tactile log of a recording directory."""
    from drivers.camera import Recording
    from perception.tactile_log import run_log

    rec = Recording.open(Path(path))
    if not rec.frames:
        raise ConfigError(f"{path}: the recording holds no frames")
    bar = ProgressBar(len(rec.frames)) if progress else None
    run = run_log(recording_inputs(rec, gravity, keypoints, config), model, rec.intrinsics.K(), T_first,
                  seed=seed, surface=surface, progress=bar)
    return run, rec


def write_outputs(out: Path, run, rec) -> dict:
    """PLY, NPZ, strip and summary of a finished log; returns the summary."""
    from perception.tactile_log import TYPE_NAMES
    from perception.tactile_log.export import overlay, write_npz, write_ply, write_strip

    out.mkdir(parents=True, exist_ok=True)
    log = run.log
    sta_labels, dominant = run.sta()
    final = log.summary_types(sta=True)
    write_ply(out / "tactile_log.ply", log.model, final)
    write_npz(out / "tactile_log.npz", log, run.poses)
    picks = np.unique(np.linspace(0, len(run.poses) - 1, min(STRIP_FRAMES, len(run.poses))).round().astype(int))
    K = rec.intrinsics.K()
    write_strip(out / "tactile_log_strip.png",
                [overlay(pinhole_frame(rec, int(i))[1], log.model, run.poses[i], sta_labels[i], K) for i in picks])
    summary = {"frames": len(run.poses), "points": len(log.model), "fps": round(run.fps, 2),
               "dominant_object_type": None if dominant is None else TYPE_NAMES[dominant],
               "points_per_type_sta": {TYPE_NAMES[k]: int((final == k).sum()) for k in range(len(TYPE_NAMES))}}
    (out / "summary.json").write_text(json.dumps(summary, indent=1))
    return summary


def sim_target(config, seed, rec, out: Path, points: int):
    """(model points, dense surface points, T_camera_object of frame 0) of the simulated cell's target;
    writes its mesh to out."""
    from sim_fakes.demos import write_mesh_ply
    from sim_fakes.world import SimCell
    from sim_fakes.world.mesh_builders import sample_surface

    with SimCell(config, seed) as cell:
        target = cell.world.target
        T_base_flange = rec.frames[0].T_base_flange
        T_world_camera = (cell.T_world_camera() if T_base_flange is None else
                          cell.truth.T_world_panda_base @ T_base_flange @ cell.truth.T_flange_camera)  # sim truth: the recording's own
        out.mkdir(parents=True, exist_ok=True)
        write_mesh_ply(out / "model.ply", target.shape.parts)
        model, _ = sample_surface(target.shape.parts, points, np.random.default_rng(0))
        surface, _ = sample_surface(target.shape.parts, SURFACE_POINTS, np.random.default_rng(1))
        return model, surface, invert(T_world_camera) @ target.T_world_object


def cmd_tactile_log(args) -> int:
    from config.loader import load_config, shipped_path
    from drivers.camera import Recording
    from perception.keypoints import load_keypoints
    from perception.sampling import load_mesh, sample_surface

    rec_dir = Path(args.recording)
    out = Path(args.out) if args.out else rec_dir / "tactile_log"
    if args.points < 10:
        raise ConfigError(f"--points {args.points}: give at least 10 model points")
    config = load_config(args.config or shipped_path("sim"))
    gravity_file = None
    if args.sim_target:
        model, surface, T_first = sim_target(config, args.seed, Recording.open(rec_dir), out, args.points)
    else:
        if args.model is None:
            raise ConfigError("give --model MESH (the object's mesh), or --sim-target for a simulated recording")
        mesh = load_mesh(args.model)
        model = sample_surface(mesh, args.points, np.random.default_rng(0))
        surface = sample_surface(mesh, SURFACE_POINTS, np.random.default_rng(1))
        T_first, gravity_file = read_first_pose(Path(args.first_pose) if args.first_pose else rec_dir / FIRST_POSE)
    gravity = args.gravity if args.gravity is not None else gravity_file
    gravity = None if gravity is None else unit_gravity(gravity, "--gravity" if args.gravity else "first pose")
    keypoints = load_keypoints(Path(args.keypoints)) if args.keypoints else None
    run, rec = run_recording(rec_dir, model, T_first, gravity, keypoints=keypoints, config=config, progress=True,
                             surface=surface)
    summary = write_outputs(out, run, rec)
    print(f"tactile log of {summary['frames']} frames ({summary['fps']} frames/s) written to {out}; "
          f"dominant object contact: {summary['dominant_object_type']}")
    return 0
