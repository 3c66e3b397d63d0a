"""Quasi-static object motion in the simulated world: pushes, toppling, falling.

Everything is quasi-static (no velocities, no dynamics), documented in docs/simulation.md:
- mass = ``object_density_kg_m3`` x the solid volume of the object's parts;
- a push moves an object once the contact force exceeds the lower of its sliding
  force ``mu_t m g`` and its tipping force ``m g r / h`` (h: contact height above its
  base, r: its centre's distance to the far bottom edge along the push); the contact
  then carries that force;
- sliding translates it along the horizontal push direction; tipping rotates it about
  the far bottom edge, and once its centre passes over that edge it falls on its side;
- objects resting or leaning on an object that moves (or is lifted) fall to the
  table and lie at their lowest resting orientation where they were;
- an object resting on another and pushed until its centre is no longer over that
  object's footprint tips over the edge and falls to the table beside it, on the push's
  side (it does not float on, and does not land inside its support);
- an object leaning on another and pushed until it no longer touches it falls to the
  table the same way, beside it on the push's side (it does not stand on, tilted in air).
A ``clamped`` object (``relation``; immobilised, as for a calibration) never gives way.
Pushed objects are not checked against each other (a pushed object may overlap its
neighbour); pushes are small in every phase the cell runs.
"""

import numpy as np

from core.polygons import contains, convex_footprint, polygon_distance
from core.transforms import apply, make_T
from sim_fakes.world.mesh_builders import sample_surface, shape_volume
from sim_fakes.world.world import SimObject, World

G = 9.81
LANDING_GAP_M = 0.002  # an object tipped off its support lands this far beside it
LANDING_STEP_M = 0.002
MAX_LANDING_SHIFT_M = 0.3
LEAN_CONTACT_M = 0.003  # a leaning object this far from what it leaned on no longer leans on it
LEAN_SAMPLES = 400
_SAMPLES: dict[int, np.ndarray] = {}
CLAMPED = "clamped"  # an object's relation when it is immobilised on the table (a calibration object)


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


def drop_if_unsupported(world: World, obj: SimObject, direction: np.ndarray | None = None) -> bool:
    """An object ``resting_on`` another whose centre (of its vertices' xy extent) has left that object's
    footprint falls to the table; True when it fell. Pushed along ``direction`` (world xy, unit), it tips
    over the support's edge and lands beside it (moved on along the push until its footprint clears
    the support's by ``LANDING_GAP_M``): dropped where its centre crossed the edge, half of it lay inside
    the support."""
    kind, _, on = obj.relation.partition(":")
    if kind != "resting_on":
        return False
    verts = _world_vertices(obj)
    centre = 0.5 * (verts[:, :2].min(axis=0) + verts[:, :2].max(axis=0))
    support = convex_footprint(_world_vertices(world.object(on))[:, :2])
    if contains(support, centre[None]).any():
        return False
    obj.relation = f"fallen_from:{on}"
    if direction is not None:
        _move_clear_of(world, obj, world.object(on), direction)
    drop_to_table(world, obj)
    return True


def push(world: World, obj: SimObject, direction: np.ndarray, depth_m: float, force_n: float, contact_z_m: float,
         *, friction: float, density: float) -> float:
    """Resolve a contact pressing ``obj`` along ``direction`` (world, unit) by ``depth_m`` with ``force_n``.

    The object gives way once the force passes the lower of its sliding force
    ``mu_t m g`` and its tipping force ``m g r / h``; it moves by the share of the
    depth the surplus force stands for, so the contact then carries the threshold.
    Returns the force (N) the contact carries after the object has moved (or not).
    """
    horizontal = np.array([direction[0], direction[1], 0.0])
    if obj.role == "table" or obj.relation == CLAMPED or np.linalg.norm(horizontal) < 0.2:
        return force_n  # pressing down, into the table or a clamped object: nothing moves
    horizontal /= np.linalg.norm(horizontal)
    weight = mass_kg(obj, density) * G
    verts = _world_vertices(obj)
    base_z = verts[:, 2].min()
    pivot = verts[verts[:, 2] < base_z + 0.005][np.argmax(verts[verts[:, 2] < base_z + 0.005] @ horizontal)].copy()
    pivot[2] = base_z
    lever = max(contact_z_m - base_z, 1e-3)
    r = max((pivot - obj.T_world_object[:3, 3]) @ horizontal, 1e-3)
    slide_n, tip_n = friction * weight, weight * r / lever
    threshold = min(slide_n, tip_n)
    if force_n <= threshold:
        return force_n
    move = depth_m * (1.0 - threshold / force_n)
    T = obj.T_world_object.copy()
    if tip_n < slide_n:
        R = _rot(np.cross([0, 0, 1.0], horizontal), move / lever)
        T[:3, :3] = R @ T[:3, :3]
        T[:3, 3] = pivot + R @ (T[:3, 3] - pivot)
        world.set_pose(obj.name, T)
        height = obj.shape.bounds()[1][2] - obj.shape.bounds()[0][2]
        if np.arccos(np.clip(T[2, 2], -1, 1)) > np.arctan2(r, height / 2):  # its centre passed the edge: it falls
            _lay_down(world, obj, horizontal)
    else:
        T[:3, 3] += horizontal * move
        world.set_pose(obj.name, T)
        drop_if_unsupported(world, obj, horizontal)
    lose_lean(world, obj, horizontal)
    release_dependents(world, obj)
    return threshold


def lose_lean(world: World, obj: SimObject, direction: np.ndarray) -> bool:
    """An object ``leaning_on`` another that a push took off it (its surface more than ``LEAN_CONTACT_M``
    from that object's) falls to the table, beside that object on the push's side (``direction``, world
    xy); True when it fell. It does not stand on, tilted in the air, once what held it up is gone."""
    kind, _, on = obj.relation.partition(":")
    if kind != "leaning_on":
        return False
    support = world.object(on)
    if support.signed_distance(apply(obj.T_world_object, _surface_samples(obj))).min() <= LEAN_CONTACT_M:
        return False
    obj.relation = f"fallen_from:{on}"
    drop_to_table(world, obj)
    _move_clear_of(world, obj, support, direction)
    return True


def _surface_samples(obj: SimObject) -> np.ndarray:
    """Points on the object's surface (its own frame), drawn once per shape."""
    key = id(obj.shape)
    if key not in _SAMPLES:
        _SAMPLES[key] = sample_surface(obj.shape.parts, LEAN_SAMPLES, np.random.default_rng(0))[0]
    return _SAMPLES[key]


def _move_clear_of(world: World, obj: SimObject, other: SimObject, direction: np.ndarray) -> None:
    """Slide ``obj`` along ``direction`` (world xy) until its footprint is ``LANDING_GAP_M`` clear of ``other``'s."""
    d = np.asarray(direction, float)[:2] / np.linalg.norm(direction[:2])
    own = convex_footprint(_world_vertices(obj)[:, :2])
    theirs = convex_footprint(_world_vertices(other)[:, :2])
    shift = 0.0
    while polygon_distance(own + d * shift, theirs) < LANDING_GAP_M and shift < MAX_LANDING_SHIFT_M:
        shift += LANDING_STEP_M
    T = obj.T_world_object.copy()
    T[:2, 3] += d * shift
    world.set_pose(obj.name, T)


def _lay_down(world: World, obj: SimObject, towards: np.ndarray) -> None:
    """A tipped object falls on its side, away from the push, bottom on the table."""
    T = obj.T_world_object.copy()
    tilt_axis = np.cross([0, 0, 1.0], towards)
    up = T[:3, 2]
    angle = np.arccos(np.clip(up @ towards, -1, 1))  # what is left of the way down to horizontal
    R = _rot(tilt_axis, angle)
    T[:3, :3] = R @ T[:3, :3]
    world.set_pose(obj.name, T)
    T[2, 3] -= _world_vertices(obj)[:, 2].min()
    world.set_pose(obj.name, T)
    obj.relation = obj.relation or "toppled"
