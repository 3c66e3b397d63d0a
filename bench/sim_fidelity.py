"""`cell bench sim-fidelity --json FILE [--seed N] [--quick]`: each modelled effect of the
simulated cell, measured, beside its published reference.

- depth: random error (per-pixel std over captures) and systematic error (per-capture mean
  offset) of a flat grey plate seen head-on at several distances (Azure Kinect: random up to
  17 mm, systematic < 11 mm + 0.1 % of distance);
- depth edges: the share of pixels at depth jumps > 20 mm that the sensor invalidates, and with
  that filter off the share that are flying pixels (> 10 mm from every surface);
- taxels: force per taxel against penetration for a flat press (XELA limit 3 N per cell,
  Contactile 15 N normal);
- contact: the force at which a UR5 move into the table protective-stops and a Panda move into it
  reflexes, against the configured limits (CB3 lowest force limit 50 N; Franka 20-25 N);
- the snapshot's contact error (mm from the true target surface) with the true geometry at
  nominal (no perturbation), the default perturbation and a 10x one: the segmented-cloud plan,
  and the same with the target from ``OracleTarget`` (reported in ``oracle_uses``).
"""

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np

DISTANCES_M = (0.4, 0.8, 1.2, 1.6, 2.0, 2.5)
SMALL_PX = 128  # depth studies use the shipped intrinsics scaled to this width: same optics, fewer rays
PRESS_MM = (0.1, 0.25, 0.5, 1.0, 2.0, 4.0, 8.0)


def _args(argv):
    p = argparse.ArgumentParser(prog="cell bench sim-fidelity", description=__doc__.split("\n\n")[0])
    p.add_argument("--json", required=True, help="write the result here")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--captures", type=int, default=8, help="captures per distance")
    p.add_argument("--quick", action="store_true", help="fewer distances and captures, one snapshot (smoke test)")
    return p.parse_args(argv)


def _small_camera(cfg, world, T, seed, **effects):
    from sim_fakes.world import SimCamera, SimClock

    cam = cfg.camera
    k = SMALL_PX / cam.intrinsics.width
    intr = cam.intrinsics.model_copy(update={"width": SMALL_PX, "height": SMALL_PX, "fx": cam.intrinsics.fx * k,
                                             "fy": cam.intrinsics.fy * k, "cx": cam.intrinsics.cx * k,
                                             "cy": cam.intrinsics.cy * k})
    fx = cfg.simulation.camera_effects.model_copy(update=effects)
    camera = SimCamera(cam.model_copy(update={"intrinsics": intr}), world, lambda: T, cfg.simulation.depth_noise,
                       SimClock(), seed=seed, effects=fx)
    camera.connect()
    return camera


def _box_world(boxes, table=True):
    """A world of axis-aligned boxes ``(name, size, centre_xy, colour)`` standing on the table."""
    from sim_fakes.world import SimObject, World, make_shape, table_object

    objects = [table_object((1.2, 0.9), 0.04)] if table else []
    for name, size, xy, colour in boxes:
        shape = make_shape("box", np.random.default_rng(0), scale_range=None, size_x=size[0], size_y=size[1],
                           size_z=size[2])
        T = np.eye(4)
        T[:2, 3] = xy
        objects.append(SimObject(name, "clutter", shape, "opaque", np.array(colour), T))
    return World(objects)


def depth_errors(cfg, seed: int, distances, captures: int) -> list[dict]:
    """Random and systematic depth error of a grey plate seen head-on, per distance."""
    from core.transforms import look_at

    world = _box_world([("plate", (6.0, 6.0, 0.01), (0.0, 0.0), (0.5, 0.5, 0.5))], table=False)
    rows = []
    for z in distances:
        T = look_at([0.0, 0.0, 0.01 + z], [0.0, 0.0, 0.0], up=(0.0, 1.0, 0.0))
        stack = []
        for k in range(captures):
            depth = _small_camera(cfg, world, T, seed * 1000 + k).capture().depth_m()
            c = SMALL_PX // 2
            stack.append(depth[c - 10:c + 10, c - 10:c + 10])
        stack = np.array(stack)
        valid = np.all(stack > 0, axis=0)
        offsets = [float((s[valid] - z).mean()) for s in stack]
        rows.append({"distance_m": z, "random_error_mm": round(float(np.median(stack[:, valid].std(axis=0))) * 1e3, 2),
                     "systematic_error_mm_max": round(max(abs(o) for o in offsets) * 1e3, 2),
                     "reference_random_mm": "up to 17", "reference_systematic_mm": round(11 + 0.001 * z * 1e3, 2)})
    return rows


def edge_figures(cfg, seed: int) -> dict:
    """Edge invalidation rate and, with the filter off, the flying-pixel share at depth jumps."""
    from core.transforms import look_at
    from perception.cloud import depth_to_cloud

    world = _box_world([("box", (0.2, 0.2, 0.15), (0.0, 0.0), (0.6, 0.3, 0.3))])
    T = look_at([0.0, -0.3, 0.8], [0.0, 0.0, 0.0], up=(0.0, 1.0, 0.0))
    ideal = _small_camera(cfg, world, T, seed, ideal=True).capture().depth_m()
    jump = np.zeros_like(ideal, bool)
    for axis in (0, 1):
        d = np.abs(np.diff(ideal, axis=axis)) > 0.02  # both pixels of a jump count as edge pixels
        after, before = [(0, 0), (0, 0)], [(0, 0), (0, 0)]
        after[axis], before[axis] = (0, 1), (1, 0)
        jump |= np.pad(d, after) | np.pad(d, before)
    out = {"edge_pixels": int(jump.sum())}
    for name, share in (("default", None), ("filter_off", 0.0)):
        extra = {} if share is None else {"edge_invalidation": share}
        cam = _small_camera(cfg, world, T, seed, **extra)
        frame = cam.capture()
        intr = cam.intrinsics()
        depth = frame.depth.copy()
        depth[~jump] = 0
        pts, _, _ = depth_to_cloud(depth, intr.K(), frame.depth_scale, distortion=intr.distortion)
        pts = pts @ T[:3, :3].T + T[:3, 3]
        flying = int((np.abs(world.signed_distance(pts)[0]) > 0.01).sum()) if len(pts) else 0
        out[name] = {"invalidated_fraction": round(float((frame.depth[jump] == 0).mean()), 3),
                     "flying_fraction": round(flying / max(int(jump.sum()), 1), 3)}
    out["reference"] = "Azure Kinect invalidates pixels at foreground/background edges; ToF mixes them (flying pixels)"
    return out


def taxel_curve(cfg, seed: int) -> dict:
    """Largest taxel force (N) against flat-press depth, per sensor."""
    from core.transforms import make_T
    from sim_fakes.world import SimClock, SimTactileSensor

    pad_down = np.column_stack([[0, 1.0, 0], [0, 0, 1.0], [1.0, 0, 0]])
    world = _box_world([("box", (0.3, 0.3, 0.1), (0.0, 0.0), (0.5, 0.5, 0.5))])
    out = {}
    for sensor_cfg in cfg.tactile:
        pose = {"T": make_T(pad_down, [0.0, 0.0, 0.5])}
        sensor = SimTactileSensor(sensor_cfg, cfg.gripper.finger, world, lambda: pose["T"], SimClock(),
                                  stiffness_n_per_m=cfg.simulation.taxel_stiffness_n_per_m, noise_n=0.0, seed=seed,
                                  model=cfg.simulation.taxels)
        curve = []
        for mm in PRESS_MM:
            pose["T"] = make_T(pad_down, [0.0, 0.0, 0.1 + cfg.gripper.finger.thickness - mm / 1000])
            curve.append({"penetration_mm": mm, "max_taxel_force_n": round(float(
                np.linalg.norm(sensor.contact_forces(), axis=1).max()), 3)})
        out[sensor_cfg.name] = {"curve": curve, "saturation_n": cfg.simulation.taxels.saturation_n[sensor_cfg.kind],
                                "reference": {"xela": "XELA manual: never more than 3 N per taxel",
                                              "contactile": "PapillArray: about 15 N normal"}[sensor_cfg.kind]}
    return out


def stop_forces(cfg, seed: int) -> dict:
    """The contact force at which a move into the table stops each arm."""
    from core.errors import SafetyStop
    from core.transforms import look_at
    from sim_fakes.world import SimCell

    out = {}
    with SimCell(cfg, seed) as cell:
        t, g = cell.truth, cell.truth.gripper
        R = np.array([[1.0, 0, 0], [0, -1.0, 0], [0, 0, -1.0]])
        for tip_z, key in ((0.03, "start"), (-0.05, "goal")):
            T = np.eye(4)
            T[:3, :3], T[:3, 3] = R, [0.0, -0.3, tip_z + g.finger_root_z_m + g.finger.length]
            pose = np.linalg.inv(t.T_world_ur5_base) @ T @ np.linalg.inv(t.T_tool0_gripper)
            try:
                cell.ur5.move_pose(pose, linear=key == "goal")
            except SafetyStop as exc:
                worst = cell.ur5.last_contact.worst()
                out["ur5"] = {"stopped": key == "goal" and worst is not None,
                                "force_n": round(worst.force_n, 1) if worst else None, "body": worst and worst.body,
                              "limit_n": cfg.simulation.contact.ur5_protective_stop_force_n, "message": str(exc),
                              "reference": "CB3 lowest configurable force limit 50 N; e-Series 25 N tolerance"}
        out.setdefault("ur5", {"stopped": False})
        T_base_world = np.linalg.inv(t.T_world_panda_base)
        for z, key in ((0.15, "start"), (-0.05, "goal")):
            T_cam = look_at([0.0, 0.2, z], [0.0, 0.2, z - 1.0], up=(0.0, 1.0, 0.0))
            try:
                cell.panda.move_pose(T_base_world @ T_cam @ np.linalg.inv(t.T_flange_camera), linear=key == "goal")
            except SafetyStop as exc:
                worst = cell.panda.last_contact.worst()
                out["panda"] = {"stopped": key == "goal" and worst is not None,
                                "force_n": round(worst.force_n, 1) if worst else None, "body": worst and worst.body,
                                "limit_n": cfg.simulation.contact.panda_collision_force_n, "message": str(exc),
                                "reference": "Franka collision thresholds about 20-25 N in its examples"}
        out.setdefault("panda", {"stopped": False})
    return out


def snapshot_errors(cfg, seed: int, scales, planners=("segmented", "oracle")) -> dict:
    """Contact error of one snapshot per perturbation scale, planned from the cloud and from the oracle."""
    from controller.snapshot import capture_snapshot
    from sim_fakes.world import OracleTarget, SceneTruth, SimCell

    rows, oracle_uses = [], 0
    base = cfg.simulation.perturbation
    for scale in scales:
        for planner in planners:
            config = cfg.model_copy(deep=True)
            config.simulation.perturbation = base.model_copy(update={"translation_m": base.translation_m * scale,
                                                                     "rotation_rad": base.rotation_rad * scale})
            cell = SimCell(config, seed)
            with cell:
                oracle = OracleTarget(cell) if planner == "oracle" else None
                try:
                    snap = capture_snapshot(cell, target=oracle.estimate() if oracle else None)
                except Exception as exc:  # a plan that finds no approach is an outcome too
                    rows.append({"perturbation_scale": scale, "planner": planner, "error": str(exc)})
                    continue
                finally:
                    oracle_uses += oracle.uses if oracle else 0
                truth = SceneTruth(cell)
                points = np.vstack([c.points for c in snap.contacts]) if snap.contacts else np.zeros((0, 3))
                rows.append({"perturbation_scale": scale, "planner": planner,
                             "perturbation": {"translation_mm": round(config.simulation.perturbation.translation_m * 1e3, 3),
                                              "rotation_deg": round(float(np.degrees(config.simulation.perturbation.rotation_rad)), 3)},
                             "true_geometry_offsets": truth.geometry_record(), "contacted": snap.touch["contacted"],
                             "stopped": snap.touch.get("stopped", ""), "contacts": len(points),
                             "contact_error_mm": round(truth.target_surface_error_mm(points), 3) if len(points) else None})
    return {"rows": rows, "oracle_uses": oracle_uses}


def main(argv: list[str]) -> int:
    args = _args(argv)
    from config.loader import load_config, shipped_path

    cfg = load_config(shipped_path("sim"))
    load = [round(x, 2) for x in os.getloadavg()]
    t0 = time.monotonic()
    distances = DISTANCES_M[::3] if args.quick else DISTANCES_M
    captures = 2 if args.quick else args.captures
    result = {
        "seed": args.seed,
        "depth": depth_errors(cfg, args.seed, distances, captures),
        "depth_edges": edge_figures(cfg, args.seed),
        "taxels": taxel_curve(cfg, args.seed),
        "stops": stop_forces(cfg, args.seed),
    }
    result["snapshot"] = (snapshot_errors(cfg, args.seed, (1.0,), ("segmented",)) if args.quick
                          else snapshot_errors(cfg, args.seed, (0.0, 1.0, 10.0)))
    result["oracle_uses"] = result["snapshot"]["oracle_uses"]
    result["details"] = {"loadavg_before": load, "loadavg_after": [round(x, 2) for x in os.getloadavg()],
                         "seconds": round(time.monotonic() - t0, 1), "captures_per_distance": captures,
                         "image_px": SMALL_PX, "cpus": os.cpu_count(), "finished": time.strftime("%Y-%m-%dT%H:%M:%S")}
    text = json.dumps(result, indent=2)
    Path(args.json).write_text(text + "\n")
    print(text)
    return 0
