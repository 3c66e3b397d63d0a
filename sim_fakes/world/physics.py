"""Quasi-static object motion in the simulated world: pushes, toppling, falling.

Everything is quasi-static (no velocities, no dynamics), documented in docs/simulation.md:
- mass = ``object_density_kg_m3`` x the solid volume of the object's parts;
- a push slides an object along the horizontal push direction once the contact
  force exceeds table friction ``mu_t m g``; the contact then carries exactly that force;
- a tall object tips instead of sliding when the push acts high enough that
  ``mu_t h > r`` (h: contact height above its base, r: the base half-width along the
  push): it is laid on its side, rotated about the far bottom edge;
- objects resting or leaning on an object that moves (or is lifted) fall to the
  table and lie at their lowest resting orientation where they were.
Pushed objects are not checked against each other (a pushed object may overlap its
neighbour); pushes are small in every phase the cell runs.
"""

import numpy as np

from core.transforms import apply, make_T
from sim_fakes.world.mesh_builders import shape_volume
from sim_fakes.world.world import SimObject, World

G = 9.81


def mass_kg(obj: SimObject, density_kg_m3: float) -> float:
    return max(abs(shape_volume(obj.shape.parts)), 1e-6) * density_kg_m3


def _rot(axis: np.ndarray, angle: float) -> np.ndarray:
    axis = axis / np.linalg.norm(axis)
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def _world_vertices(obj: SimObject) -> np.ndarray:
    return np.vstack([apply(obj.T_world_object, p.vertices) for p in obj.shape.parts])


def drop_to_table(world: World, obj: SimObject) -> None:
    """Lay ``obj`` on the table at its current xy: the lowest of upright / on its side, bottom at z = 0."""
    lo, hi = obj.shape.bounds()
    size = hi - lo
    R = obj.T_world_object[:3, :3]
    yaw = np.arctan2(R[1, 0], R[0, 0])
    upright = _rot(np.array([0, 0, 1.0]), yaw)
    if size[2] > min(size[0], size[1]) * 1.2:  # taller than wide: it ends on its side
        axis = upright[:, 0] if size[1] < size[0] else upright[:, 1]
        upright = _rot(axis, np.pi / 2) @ upright
    T = make_T(upright, obj.T_world_object[:3, 3])
    obj_T = T.copy()
    world.set_pose(obj.name, obj_T)
    z_min = _world_vertices(obj)[:, 2].min()
    obj_T[2, 3] -= z_min
    world.set_pose(obj.name, obj_T)


def release_dependents(world: World, moved: SimObject) -> list[str]:
    """Objects resting or leaning on ``moved`` fall to the table; returns their names."""
    fallen = []
    for obj in world.objects:
        kind, _, on = obj.relation.partition(":")
        if kind in ("resting_on", "leaning_on") and on == moved.name:
            obj.relation = f"fallen_from:{moved.name}"
            drop_to_table(world, obj)
            fallen.append(obj.name)
    return fallen


def push(world: World, obj: SimObject, direction: np.ndarray, depth_m: float, force_n: float, contact_z_m: float,
         *, stiffness: float, friction: float, density: float) -> float:
    """Resolve a contact pressing ``obj`` along ``direction`` (world, unit) by ``depth_m``.

    Returns the force (N) the contact carries after the object has moved (or not).
    """
    horizontal = np.array([direction[0], direction[1], 0.0])
    if obj.role == "table" or np.linalg.norm(horizontal) < 0.2 or obj.relation.startswith("grasped"):
        return force_n  # pressing down or into the table: nothing moves
    horizontal /= np.linalg.norm(horizontal)
    slide_n = friction * mass_kg(obj, density) * G
    if force_n <= slide_n:
        return force_n
    verts = _world_vertices(obj)
    base_z = verts[:, 2].min()
    along = verts[verts[:, 2] < base_z + 0.005] @ horizontal
    centre = obj.T_world_object[:3, 3] @ horizontal
    r = max(along.max() - centre, 1e-3)
    if friction * (contact_z_m - base_z) > r:  # tips over before it slides
        pivot = verts[np.argmax(verts @ horizontal)].copy()
        pivot[2] = base_z
        R = _rot(np.cross([0, 0, 1.0], horizontal), np.pi / 2)
        T = obj.T_world_object.copy()
        T[:3, :3] = R @ T[:3, :3]
        T[:3, 3] = pivot + R @ (T[:3, 3] - pivot)
        world.set_pose(obj.name, T)
        T[2, 3] -= _world_vertices(obj)[:, 2].min()
        world.set_pose(obj.name, T)
        obj.relation = obj.relation or "toppled"
    else:
        T = obj.T_world_object.copy()
        T[:3, 3] += horizontal * max(depth_m - slide_n / stiffness, 0.0)
        world.set_pose(obj.name, T)
    release_dependents(world, obj)
    return slide_n
