"""Files of a snapshot directory: images, clouds, the scene's ground truth and
a top view with the touch marked."""

import json
from pathlib import Path

import cv2
import numpy as np
import open3d as o3d
from scipy.spatial import ConvexHull

from sim_fakes.world import SceneTruth


TOPVIEW_RES_M = 0.002  # height-map cell for the top view


def write_cloud(path: Path, points: np.ndarray, colours: np.ndarray | None = None, normals=None) -> None:
    if not len(points):  # open3d refuses an empty cloud; an empty PLY still says "nothing"
        path.write_text("ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float y\n"
                        "property float z\nend_header\n")
        return
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.asarray(points, float).reshape(-1, 3)))
    if colours is not None and len(colours):
        cloud.colors = o3d.utility.Vector3dVector(np.asarray(colours, float) / 255.0)
    if normals is not None and len(normals):
        cloud.normals = o3d.utility.Vector3dVector(np.asarray(normals, float))
    if not o3d.io.write_point_cloud(str(path), cloud, write_ascii=False):
        raise OSError(f"could not write {path}")


def scene_record(snap) -> dict:
    cell = snap.cell
    truth = SceneTruth(cell)  # ground truth recorded next to what the cell saw; never planned with
    objects = snap.objects_at_view or truth.objects_record()
    intr = cell.camera.intrinsics()
    return {
        "seed": cell.seed, "config": cell.config.name, "frame": "world (table centre, z up)", "units": "m, rad",
        "objects": objects,  # when the frame was taken
        "objects_after_touch": truth.objects_record(),  # a touch may push, tip or topple
        "camera": {"T_world_camera": snap.T_world_camera.tolist(), "intrinsics": intr.model_dump(),
                   "depth_scale": snap.frame.depth_scale, "t_ns": snap.frame.t_ns},
        "true_geometry_offsets": truth.geometry_record(),
        "target_estimate": None if snap.target is None else {
            "lo": snap.target.lo.tolist(), "hi": snap.target.hi.tolist(), "axis_xy": snap.target.axis_xy.tolist(),
            "radius_m": snap.target.radius_m, "points": len(snap.target.points)},
        "touch": snap.touch,
        "contacts": [{"sensor": c.sensor, "taxels": c.taxels.tolist(), "forces_n": np.round(c.forces_n, 4).tolist()}
                     for c in snap.contacts],
    }


def height_map(world, lo_xy, hi_xy, res=TOPVIEW_RES_M):
    """Orthographic top view: (height m, instance id) per cell, by ray casting straight down."""
    xs = np.arange(lo_xy[0], hi_xy[0], res)
    ys = np.arange(lo_xy[1], hi_xy[1], res)
    gx, gy = np.meshgrid(xs, ys)
    origins = np.column_stack([gx.ravel(), gy.ravel(), np.full(gx.size, 2.0)])
    hit = world.cast_rays(np.hstack([origins, np.tile([0.0, 0.0, -1.0], (gx.size, 1))]))
    height = np.where(np.isfinite(hit["t_hit"]), 2.0 - hit["t_hit"], np.nan).reshape(gx.shape)
    return height, hit["object_index"].reshape(gx.shape), (xs[0], xs[-1], ys[0], ys[-1])


def write_topview(snap, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    world = SceneTruth(snap.cell).world
    region = snap.cell.config.simulation.placement_region
    height, ids, extent = height_map(world, np.array(region.min[:2]) - 0.05, np.array(region.max[:2]) + 0.05)
    colours = np.array([o.colour for o in world.objects])
    image = colours[np.clip(ids, 0, None)] * (0.55 + 0.45 * np.clip(np.nan_to_num(height) / 0.3, 0, 1))[..., None]
    fig, ax = plt.subplots(figsize=(7, 7), dpi=110)
    ax.imshow(image, origin="lower", extent=extent)
    # The target's footprint outline, even where objects resting on it hide it from above.
    footprint = np.vstack([p.vertices[:, :2] for p in world.target.world_parts()])
    hull = footprint[ConvexHull(footprint).vertices]
    ax.fill(hull[:, 0], hull[:, 1], fill=False, edgecolor="white", linestyle="--", linewidth=2, label="target footprint")
    for obj in world.objects[1:]:
        x, y = obj.T_world_object[:2, 3]
        if obj.relation.startswith("resting"):  # it lies over the target: keep both labels readable
            y += 0.035
        weight = "bold" if obj.role == "target" else "normal"
        ax.text(x, y, f"{obj.name}\n{obj.shape.category}\n{obj.material}", fontsize=6, ha="center", color="black",
                weight=weight, bbox={"facecolor": "white", "alpha": 0.6, "pad": 1, "edgecolor": "none"})
    touch = snap.touch
    start, direction = np.array(touch["approach_start_world"]), np.array(touch["approach_direction_world"])
    ax.annotate("", xy=start[:2] + direction[:2] * 0.03, xytext=start[:2] - direction[:2] * 0.06,
                arrowprops={"arrowstyle": "->", "color": "red", "lw": 2})
    for c in snap.contacts:
        ax.scatter(c.points[:, 0], c.points[:, 1], s=14, c="red", marker="x", label=f"contacts ({c.sensor})")
    cam = snap.T_world_camera[:3, 3]
    ax.set_title(f"seed {snap.cell.seed}: target = {world.target.shape.category} ({world.target.material}); "
                 f"camera at ({cam[0]:.2f}, {cam[1]:.2f}, {cam[2]:.2f}) m")
    ax.set_xlabel("world x (m)")
    ax.set_ylabel("world y (m)")
    ax.legend(loc="lower right", fontsize=7)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def write_all(snap, out: Path) -> None:
    cv2.imwrite(str(out / "colour.png"), cv2.cvtColor(snap.frame.colour, cv2.COLOR_RGB2BGR))
    cv2.imwrite(str(out / "depth.png"), snap.frame.depth)
    if snap.truth is not None:  # replayed frames carry no ground-truth masks
        cv2.imwrite(str(out / "instance_mask.png"), snap.truth.instance.astype(np.uint16))
    write_cloud(out / "cloud.ply", snap.cloud_world, snap.cloud_colours)
    pts = np.vstack([c.points for c in snap.contacts]) if snap.contacts else np.zeros((0, 3))
    nrm = np.vstack([-c.normals for c in snap.contacts]) if snap.contacts else np.zeros((0, 3))
    write_cloud(out / "contacts.ply", pts, normals=nrm)
    (out / "scene.json").write_text(json.dumps(scene_record(snap), indent=1))
    write_topview(snap, out / "topview.png")
