"""The simulated world: one source of truth for object meshes and poses.

The world frame sits at the centre of the table top, z up. Each object keeps
its meshes in its own canonical frame and a pose ``T_world_object``; the fake
camera ray-casts all of them, the fake fingers query their signed distance and
pushes or grasps change their poses.
"""

from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import open3d as o3d

from core.errors import SceneError
from core.transforms import apply, invert
from sim_fakes.world.shapes import Part, ShapeInstance, make_shape, part_to_open3d

Material = Literal["opaque", "transparent", "specular"]
MATERIALS: tuple[Material, ...] = ("opaque", "transparent", "specular")


@dataclass
class SimObject:
    """One object in the world: its shape, material and pose (``T_world_object``)."""

    name: str
    role: Literal["target", "clutter", "table"]
    shape: ShapeInstance
    material: Material
    colour: np.ndarray  # (3,) RGB in [0, 1]
    T_world_object: np.ndarray
    relation: str = ""  # e.g. "resting_on:target", "leaning_on:target", "clamped"
    texture: object = None  # a texture.PlanarTexture printed on its top face (the colour stream shows it)
    _sdf_scenes: list = field(default_factory=list, repr=False)
    _bounds: tuple | None = field(default=None, repr=False)

    def sdf_scenes(self) -> list:
        """One RaycastingScene per part (object frame): a union's SDF is the min over parts."""
        if not self._sdf_scenes:
            for part in self.shape.parts:
                scene = o3d.t.geometry.RaycastingScene()
                scene.add_triangles(part_to_open3d(part))
                self._sdf_scenes.append(scene)
        return self._sdf_scenes

    def signed_distance(self, points_world: np.ndarray) -> np.ndarray:
        """Signed distance (m, negative inside) from world points to this object."""
        local = apply(invert(self.T_world_object), points_world).astype(np.float32)
        query = o3d.core.Tensor(local)
        sdf = [s.compute_signed_distance(query).numpy() for s in self.sdf_scenes()]
        return np.min(sdf, axis=0).astype(np.float64)

    def exit_distances(self, points_world: np.ndarray, directions: np.ndarray, *, max_m: float = np.inf,
                       steps: int = 24, tolerance_m: float = 2e-4) -> np.ndarray:
        """How far (m) each point inside this object moves along its direction (world, unit; one for all or
        one per point) until it is out: sphere tracing, each step the point's distance to the nearest
        surface, which keeps it inside. NaN for a point still inside after ``steps`` steps or ``max_m``."""
        p = np.array(points_world, float)
        d = np.broadcast_to(np.asarray(directions, float), p.shape)
        moved = np.zeros(len(p))
        open_ = np.ones(len(p), bool)
        for _ in range(steps):
            depth = -self.signed_distance(p[open_])
            out = depth <= tolerance_m
            open_[np.flatnonzero(open_)[out]] = False
            if not open_.any():
                break
            step = np.maximum(depth[~out], tolerance_m)
            p[open_] += d[open_] * step[:, None]
            moved[open_] += step
            open_ &= moved <= max_m
        moved[open_ | (moved > max_m)] = np.nan
        return moved

    def surface_normals(self, points_world: np.ndarray) -> np.ndarray:
        """Outward unit normals (world) of the surface nearest each point, on the part nearest it."""
        local = apply(invert(self.T_world_object), points_world).astype(np.float32)
        query = o3d.core.Tensor(local)
        best, normals = np.full(len(local), np.inf), np.zeros((len(local), 3))
        for scene in self.sdf_scenes():
            d = scene.compute_signed_distance(query).numpy()
            n = scene.compute_closest_points(query)["primitive_normals"].numpy()
            better = d < best
            best[better], normals[better] = d[better], n[better]
        return normals @ self.T_world_object[:3, :3].T

    def world_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned bounds (m) of the posed object in the world frame (cached per pose)."""
        key = self.T_world_object.tobytes()
        if self._bounds is None or self._bounds[0] != key:
            verts = np.vstack([apply(self.T_world_object, p.vertices) for p in self.shape.parts])
            self._bounds = (key, verts.min(axis=0), verts.max(axis=0))
        return self._bounds[1], self._bounds[2]

    def world_parts(self) -> list[Part]:
        return [Part(apply(self.T_world_object, p.vertices), p.triangles, p.name) for p in self.shape.parts]


def table_object(size_xy, thickness: float) -> SimObject:
    """The table as a box whose top face is the world's z = 0 plane."""
    shape = make_shape("box", np.random.default_rng(0), scale_range=None,
                       size_x=size_xy[0], size_y=size_xy[1], size_z=thickness)
    T = np.eye(4)
    T[2, 3] = -thickness
    return SimObject("table", "table", shape, "opaque", np.array([0.55, 0.45, 0.35]), T)


class World:
    """The table and every object on it, with cached ray-casting geometry."""

    def __init__(self, objects: list[SimObject], seed: int = 0):
        names = [o.name for o in objects]
        if len(set(names)) != len(names):
            raise SceneError(f"object names must be unique, got {names}")
        self.objects = objects
        self.seed = seed
        self._scene = None
        self._geometry_owner = np.zeros(0, dtype=np.int64)
        self.version = 0  # counts object moves: readers may cache what they computed from the poses

    def object(self, name: str) -> SimObject:
        for obj in self.objects:
            if obj.name == name:
                return obj
        raise SceneError(f"no object named {name!r}; objects are {[o.name for o in self.objects]}")

    @property
    def target(self) -> SimObject:
        return next(o for o in self.objects if o.role == "target")

    def set_pose(self, name: str, T_world_object: np.ndarray) -> None:
        """Move an object (a push or a grasp); ray-casting geometry is rebuilt lazily."""
        self.object(name).T_world_object = np.asarray(T_world_object, float).copy()
        self._scene = None
        self.version += 1

    def cast_rays(self, rays: np.ndarray, *, exclude_materials: tuple[str, ...] = ()) -> dict:
        """Cast (N,6) rays (origin, unit direction; world frame) at the posed objects.

        Returns ``t_hit`` (m, inf on a miss), ``normals`` (N,3) and ``object_index``
        (N,) into ``self.objects``, -1 on a miss. The full scene is cached until an
        object moves; a scene without some materials is built for the call.
        """
        if exclude_materials:
            scene, owner = self._build_scene(exclude_materials)
        else:
            if self._scene is None:
                self._scene, self._geometry_owner = self._build_scene(())
            scene, owner = self._scene, self._geometry_owner
        hit = scene.cast_rays(o3d.core.Tensor(np.asarray(rays, np.float32)))
        t = hit["t_hit"].numpy().astype(np.float64)
        gid = hit["geometry_ids"].numpy().astype(np.int64)
        index = np.full(len(gid), -1)
        hits = np.isfinite(t)
        index[hits] = owner[gid[hits]]
        return {"t_hit": t, "normals": hit["primitive_normals"].numpy().astype(np.float64), "object_index": index}

    def _build_scene(self, exclude_materials) -> tuple:
        """(scene, geometry id -> object index array) of every object not made of an excluded material."""
        scene = o3d.t.geometry.RaycastingScene()
        owner = []
        for index, obj in enumerate(self.objects):
            if obj.material in exclude_materials:
                continue
            for part in obj.world_parts():
                if scene.add_triangles(part_to_open3d(part)) != len(owner):
                    raise SceneError("open3d numbered ray-casting geometries out of order")
                owner.append(index)
        return scene, np.array(owner, dtype=np.int64)

    def signed_distance(self, points_world: np.ndarray, *, skip: tuple[str, ...] = (),
                        max_distance_m: float = np.inf) -> tuple[np.ndarray, np.ndarray]:
        """Signed distance (m) to the nearest object and that object's index (-1: none).

        Objects whose bounds lie farther than the current best distance are
        skipped, which keeps finger queries cheap in dense clutter. With
        ``max_distance_m`` (e.g. 0 for penetration only) points farther than that
        from every object's bounds read ``inf`` and cost nothing.
        """
        points_world = np.atleast_2d(points_world)
        best = np.full(len(points_world), np.inf if np.isinf(max_distance_m) else max_distance_m + 1e-9)
        owner = np.full(len(points_world), -1)
        for index, obj in enumerate(self.objects):
            if obj.name in skip:
                continue
            lo, hi = obj.world_bounds()
            gap = np.linalg.norm(np.maximum(0, np.maximum(lo - points_world, points_world - hi)), axis=1)
            near = gap < best
            if not near.any():
                continue
            d = obj.signed_distance(points_world[near])
            sel = np.flatnonzero(near)[d < best[near]]
            best[sel] = d[d < best[near]]
            owner[sel] = index
        best[owner < 0] = np.inf
        return best, owner
