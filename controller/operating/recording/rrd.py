"""Write ``run.rrd`` for a run directory: the event stream on the ``event`` (seq) and ``time``
timelines, and the phases' files at the event that recorded their phase as done.

Entities (docs/operating.md):
    cell/state, cell/phase, cell/commands, cell/operator, cell/errors    text logs from the events
    world/actions/<phase>           3-D points of the actions' targets (fields with 3 numbers)
    world/poses/<T_name>            poses over time from events' ``T_*`` 4x4 fields (robot poses)
    world/phases/<phase>/<stem>     clouds, points and poses the phase wrote
    images/<phase>/<stem>           camera frames, depth, masks
    files/<phase>/<stem>            the phase's JSON documents
"""

import json
import os
from datetime import datetime
from pathlib import Path

import numpy as np

import controller.operating.recording.run_files as rf
from controller.supervisor.run_record import EVENTS

RECORDING = "run.rrd"
APPLICATION = "visuotactile_cell"
_TEXT = {"state": "cell/state", "phase_enter": "cell/phase", "phase_exit": "cell/phase", "phase_done": "cell/phase",
         "phase_retry": "cell/phase", "command": "cell/commands", "refused": "cell/commands",
         "confirm_request": "cell/operator", "error": "cell/errors", "resume": "cell/state", "exit_held": "cell/state"}
_LEVEL = {"error": "ERROR", "refused": "WARN", "phase_retry": "WARN", "confirm_request": "WARN"}
_SKIP_FIELDS = {"seq", "kind", "t_mono_ns", "t_wall"}


def read_events(run_dir: Path) -> list[dict]:
    events = []
    for line in (Path(run_dir) / EVENTS).read_text(encoding="utf-8").splitlines():
        try:
            events.append(json.loads(line))
        except ValueError:
            break  # a torn last line (a crash) ends the log
    return events


def write_recording(run_dir: Path, out: Path | None = None) -> Path:
    """Build the recording of ``run_dir`` into ``out`` (default ``run_dir/run.rrd``, replaced atomically)."""
    import rerun as rr

    run_dir = Path(run_dir)
    out = Path(out) if out else run_dir / RECORDING
    tmp = out.with_name(f".{out.name}.tmp")
    events = read_events(run_dir)
    rec = rr.RecordingStream(APPLICATION, recording_id=run_dir.name)
    rec.save(str(tmp))
    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    for event in events:
        _at(rec, event)
        _log_event(rr, rec, event)
    done_at = {e["phase"]: e for e in events if e["kind"] == "phase_done"}
    for f in rf.run_files(run_dir):
        when = done_at.get(f.phase) or (events[-1] if events else None)
        if when is not None:
            _at(rec, when)
        if f.step is None:
            rec.disable_timeline("step")
        else:
            rec.set_time("step", sequence=f.step)
        _log_file(rr, rec, f)
    rec.flush()
    rec.disconnect()
    os.replace(tmp, out)
    return out


def _at(rec, event: dict) -> None:
    rec.set_time("event", sequence=int(event["seq"]))
    if event.get("t_wall"):
        rec.set_time("time", timestamp=datetime.fromisoformat(event["t_wall"]))


def _describe(event: dict) -> str:
    kind = event["kind"]
    if kind == "state":
        why = f" ({event['reason']})" if event.get("reason") else ""
        return f"{event['from']} -> {event['to']}{why}"
    fields = {k: v for k, v in event.items() if k not in _SKIP_FIELDS and not k.startswith("T_")}
    return f"{kind} " + json.dumps(fields, sort_keys=True)


def _log_event(rr, rec, event: dict) -> None:
    kind = event["kind"]
    if kind in _TEXT:
        rec.log(_TEXT[kind], rr.TextLog(_describe(event), level=_LEVEL.get(kind, "INFO")))
    if kind == "action":
        phase = event.get("phase", "unknown")
        rec.log(f"cell/actions/{phase}", rr.TextLog(_describe(event)))
        targets = [v for k, v in event.items() if k not in _SKIP_FIELDS and _is_point(v)]
        if targets:
            rec.log(f"world/actions/{phase}", rr.Points3D(np.asarray(targets, float), radii=0.005))
    for key, value in event.items():
        if key.startswith("T_") and rf.is_pose(value):
            _log_pose(rr, rec, f"world/poses/{key}", np.asarray(value, float))


def _is_point(value) -> bool:
    return isinstance(value, list) and len(value) == 3 and all(isinstance(v, (int, float)) for v in value)


def _log_pose(rr, rec, entity: str, T: np.ndarray) -> None:
    rec.log(entity, rr.Transform3D(translation=T[:3, 3], mat3x3=T[:3, :3]))


def _log_file(rr, rec, f: rf.RunFile) -> None:
    if f.kind == "cloud":
        points, colours = rf.read_cloud(f.path)
        rec.log(f"world/phases/{f.phase}/{f.stem}", rr.Points3D(points, colors=colours, radii=0.002))
    elif f.kind == "image":
        _log_image(rr, rec, f"images/{f.phase}/{f.stem}", rf.read_image(f.path), mask="mask" in f.stem)
    elif f.kind == "json":
        doc = rf.read_json(f.path)
        rec.log(f"files/{f.phase}/{f.stem}", rr.TextDocument(json.dumps(doc, indent=2)[:50_000]))
        for path, T in rf.poses_in(doc):
            _log_pose(rr, rec, f"world/phases/{f.phase}/{f.stem}/{path}", T)
    else:
        for name, array in rf.read_arrays(f).items():
            _log_array(rr, rec, f"{f.phase}/{f.stem}" + (f"/{name}" if name else ""), array, f.stem)


def _log_array(rr, rec, path: str, array: np.ndarray, stem: str) -> None:
    if array.ndim == 2 and array.shape[1] == 3 and array.dtype.kind == "f":
        rec.log(f"world/phases/{path}", rr.Points3D(array, radii=0.002))
    elif array.shape == (4, 4) and rf.is_pose(array):
        _log_pose(rr, rec, f"world/phases/{path}", array)
    elif array.ndim == 3 and array.shape[1:] == (4, 4):
        for i, T in enumerate(array):  # a pose trajectory: one step per pose
            rec.set_time("step", sequence=i)
            _log_pose(rr, rec, f"world/phases/{path}", T)
    elif array.ndim == 2 or (array.ndim == 3 and array.shape[2] in (3, 4)):
        _log_image(rr, rec, f"images/{path}", array, mask="mask" in stem)
    else:
        rec.log(f"arrays/{path}", rr.Tensor(array))


def _log_image(rr, rec, entity: str, image: np.ndarray, *, mask: bool) -> None:
    if image.ndim == 2 and image.dtype == np.uint16:
        rec.log(entity, rr.DepthImage(image, meter=1000.0))  # the cell's depth PNGs are millimetres
    elif image.ndim == 2 and image.dtype.kind == "f":
        rec.log(entity, rr.DepthImage(image, meter=1.0))
    elif image.ndim == 2 and mask:
        rec.log(entity, rr.SegmentationImage(image))
    else:
        rec.log(entity, rr.Image(image))
