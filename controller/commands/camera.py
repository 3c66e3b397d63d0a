"""``cell camera``: record the viewer's camera to a directory, and check recordings.

``cell camera record --out DIR [--seconds S] [--config FILE] [--sim]`` writes the
format described in ``drivers.camera.recording`` (docs/cameras.md). With ``--sim``
it records the simulated cell's camera, advancing simulated time one frame period
per frame, with the Panda flange pose of every frame. Otherwise it opens the
configured camera (default: the shipped cell.yaml) for S wall-clock seconds; the
flange pose is recorded as null until a real Panda driver is wired into the cell.
"""

import time
from pathlib import Path

from config.loader import load_config, shipped_path
from core.errors import ConfigError
from drivers.camera import EndOfStream, Recording, RecordingWriter, describe_replay, open_camera


def register(subparsers) -> None:
    camera = subparsers.add_parser("camera", help="the viewer's RGB-D camera: record, check recordings")
    sub = camera.add_subparsers(dest="camera_command", required=True)
    rec = sub.add_parser("record", help="record colour, depth, intrinsics, timestamps and flange poses")
    rec.add_argument("--out", required=True, help="directory to create (must be new or empty)")
    rec.add_argument("--seconds", type=float, default=5.0, help="how long to record (s; simulated time with --sim)")
    rec.add_argument("--config", default=None, help="config file (default: shipped cell.yaml, sim.yaml with --sim)")
    rec.add_argument("--sim", action="store_true", help="record the simulated cell's camera")
    rec.add_argument("--seed", type=int, default=None, help="scene seed with --sim (default: simulation.seed)")
    rec.set_defaults(func=cmd_record)
    chk = sub.add_parser("check", help="validate a recording (every frame) or an MKV/bag file and summarise it")
    chk.add_argument("path")
    chk.set_defaults(func=cmd_check)


def cmd_record(args) -> int:
    if args.seconds <= 0:
        raise ConfigError(f"--seconds {args.seconds}: give a positive duration")
    config = load_config(args.config or shipped_path("sim" if args.sim else "cell"))
    out = Path(args.out)
    frames, posed = record_sim(config, out, args.seconds, args.seed) if args.sim else record_real(config, out, args.seconds)
    print(f"recorded {frames} frames to {out} ({posed} with flange pose)")
    return 0


def record_sim(config, out: Path, seconds: float, seed: int | None) -> tuple[int, int]:
    """Record the simulated camera: one frame per simulated period, with the Panda flange pose."""
    from sim_fakes.world import SimCell

    cam = config.camera
    n = max(1, round(seconds * cam.fps))
    with RecordingWriter(out, cam.intrinsics, cam.depth_scale, device="simulated camera") as writer, \
            SimCell(config, seed) as cell:
        for _ in range(n):
            cell.clock.advance(1.0 / cam.fps)
            frame = cell.camera.capture(timeout_s=cam.frame_timeout_s)
            writer.add(frame, cell.panda.tool_pose().T_base_tool)
    return n, n


def record_real(config, out: Path, seconds: float) -> tuple[int, int]:
    """Record the configured camera (or replay) for ``seconds`` of wall-clock time."""
    cam = config.camera
    with open_camera(cam) as camera:
        info = getattr(camera, "info", None)
        with RecordingWriter(out, camera.intrinsics(), _depth_scale(camera, cam.depth_scale),
                             device=getattr(info, "device", cam.kind), serial=getattr(info, "serial", "")) as writer:
            deadline = time.monotonic() + seconds
            while time.monotonic() < deadline:
                try:
                    writer.add(camera.capture(timeout_s=cam.frame_timeout_s), None)
                except EndOfStream:  # a replayed recording ran out before the time did
                    break
            return writer.frame_count, 0


def _depth_scale(camera, default: float) -> float:
    info = getattr(camera, "info", None)
    return float(info.depth_scale) if info is not None else default


def cmd_check(args) -> int:
    path = Path(args.path)
    if path.is_dir():
        rec = Recording.open(path)
        for i in range(len(rec.frames)):  # decodes and checksums every frame
            rec.load(i)
    print(describe_replay(path))
    return 0
