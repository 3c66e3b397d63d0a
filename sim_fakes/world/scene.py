"""Seeded generator of dense clutter around one target object.

The target stands upright near the middle of the placement region. Around it:
``leaning_on_target`` slabs standing on the table and tilted until they
touch it, ``resting_on_target`` flat objects lying on its top, then
``clutter_count`` boxes, cans and distractor objects packed close by. Nothing
interpenetrates: every placement is checked against the objects already placed
by signed distance on sampled surface points.
"""

import numpy as np

from config.schema import SimulationConfig, Table
from core.errors import SceneError
from core.transforms import apply, make_T
from sim_fakes.world.shapes import CATEGORIES, CLUTTER_KINDS, ShapeInstance, make_shape, sample_surface
from sim_fakes.world.world import MATERIALS, SimObject, World, table_object

CLEARANCE_M = 0.002  # gap kept between placed objects, so contact means the fingers, not the scene
PLACEMENT_TRIES = 300
SURFACE_SAMPLES = 400  # per object, for the non-penetration check
DISTRACTOR_FRACTION = 0.3  # share of clutter drawn from the object categories, as a real shelf mixes both
CLUTTER_SPREAD_M = 0.08  # initial std-dev of clutter positions around the target: dense, not uniform
REDRAW_EVERY = 60  # failed tries before a clutter object is redrawn and the spread widened


def _rot_z(yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def _rot_axis(axis: np.ndarray, angle: float) -> np.ndarray:
    axis = axis / np.linalg.norm(axis)
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


class SceneBuilder:
    """Places objects one by one, refusing any that would touch what is already there."""

    def __init__(self, sim: SimulationConfig, table: Table, rng: np.random.Generator):
        self.sim, self.table, self.rng = sim, table, rng
        self.objects: list[SimObject] = [table_object(table.size_xy, table.thickness)]
        self._samples: dict[int, tuple[ShapeInstance, np.ndarray]] = {}

    def material(self) -> str:
        weights = np.array([self.sim.material_weights.get(m, 0.0) for m in MATERIALS])
        if weights.sum() <= 0:
            raise SceneError("simulation.material_weights: all weights are zero; give at least one a positive weight")
        return str(self.rng.choice(MATERIALS, p=weights / weights.sum()))

    def colour(self) -> np.ndarray:
        return self.rng.uniform(0.15, 0.95, 3)

    def _surface(self, shape: ShapeInstance) -> np.ndarray:
        """Surface samples of a shape (object frame), drawn once per shape."""
        key = id(shape)
        if key not in self._samples:
            rng = np.random.default_rng(len(self._samples))
            self._samples[key] = (shape, sample_surface(shape.parts, SURFACE_SAMPLES, rng)[0])
        return self._samples[key][1]

    def fits(self, name: str, shape: ShapeInstance, T: np.ndarray, ignore: tuple[str, ...] = ()) -> bool:
        """True when the posed shape stays inside the region and clear of every other object."""
        pts = apply(T, self._surface(shape))
        region = self.sim.placement_region
        if np.any(pts[:, :2] < region.min[:2]) or np.any(pts[:, :2] > region.max[:2]):
            return False
        if pts[:, 2].min() < -1e-6:  # below the table top
            return False
        probe = SimObject(name, "clutter", shape, "opaque", np.zeros(3), T)
        for obj in self.objects[1:]:
            if obj.name in ignore:
                continue
            # Both directions: a small object can sit wholly inside a large one's bounds.
            if obj.signed_distance(pts).min() < CLEARANCE_M:
                return False
            theirs = apply(obj.T_world_object, self._surface(obj.shape))
            if probe.signed_distance(theirs).min() < CLEARANCE_M:
                return False
        return True

    def add(self, name, role, shape, T, relation="") -> SimObject:
        obj = SimObject(name, role, shape, self.material(), self.colour(), T, relation)
        self.objects.append(obj)
        return obj

    # --- the target and what touches it --------------------------------------------

    def place_target(self) -> SimObject:
        category = self.sim.target_category
        if category == "any":
            category = str(self.rng.choice(CATEGORIES))
        shape = make_shape(category, self.rng)
        xy = self.rng.uniform(-0.05, 0.05, 2)
        T = make_T(_rot_z(self.rng.uniform(-np.pi, np.pi)), [xy[0], xy[1], 0.0])
        if not self.fits("target", shape, T):
            raise SceneError(
                f"the {category} target ({np.ptp(shape.bounds(), axis=0)} m) does not fit the placement "
                f"region {self.sim.placement_region.min}..{self.sim.placement_region.max}; enlarge "
                f"simulation.placement_region"
            )
        target = self.add("target", "target", shape, T)
        if self.sim.target_material != "any":  # drawn all the same: the rest of the scene keeps its draws
            target.material = self.sim.target_material
        return target

    def place_resting(self, target: SimObject, k: int) -> None:
        """A flat object (a lid, a card) lying on the target's top, centred near its axis."""
        lo, hi = target.world_bounds()
        span = max(hi[0] - lo[0], hi[1] - lo[1])
        # Lids about as wide as the target: a wider one would overhang into the leaning slabs.
        for attempt in range(PLACEMENT_TRIES):
            if attempt % REDRAW_EVERY == 0:  # each redraw is smaller, to clear what leans on the target
                shrink = 1.0 - 0.15 * attempt / REDRAW_EVERY
                shape = make_shape("flat_box", self.rng, size_x=span * shrink * self.rng.uniform(0.8, 1.2),
                                   size_y=span * shrink * self.rng.uniform(0.6, 1.0),
                                   thickness=self.rng.uniform(0.004, 0.012))
            xy = target.T_world_object[:2, 3] + self.rng.normal(0, 0.008, 2)
            T = make_T(_rot_z(self.rng.uniform(-np.pi, np.pi)), [xy[0], xy[1], hi[2] + CLEARANCE_M / 2])
            if self.fits(f"resting_{k}", shape, T, ignore=("target",)):
                self.add(f"resting_{k}", "clutter", shape, T, "resting_on:target")
                return
        raise SceneError(f"could not rest a flat object on the target after {PLACEMENT_TRIES} tries; "
                         f"set simulation.resting_on_target lower")

    def place_leaning(self, target: SimObject, k: int) -> None:
        """A slab standing on the table, tilted about its bottom edge until it touches the target."""
        shape = make_shape("flat_box", self.rng)
        lo, hi = shape.bounds()
        thickness, width = hi[2] - lo[2], hi[0] - lo[0]
        t_lo, t_hi = target.world_bounds()
        radius = 0.5 * max(t_hi[0] - t_lo[0], t_hi[1] - t_lo[1])
        centre = target.T_world_object[:3, 3]
        for _ in range(PLACEMENT_TRIES // 10):
            azimuth = self.rng.uniform(-np.pi, np.pi)
            outward = np.array([np.cos(azimuth), np.sin(azimuth), 0.0])
            distance = radius + self.rng.uniform(0.02, 0.06)
            T = self._lean_pose(target, shape, centre, outward, distance, thickness, width)
            if T is not None and self.fits(f"leaning_{k}", shape, T, ignore=("target",)):
                self.add(f"leaning_{k}", "clutter", shape, T, "leaning_on:target")
                return
        raise SceneError(f"could not lean a slab against the target after {PLACEMENT_TRIES // 10} tries; "
                         f"set simulation.leaning_on_target lower")

    def _lean_pose(self, target, shape, centre, outward, distance, thickness, width):
        """Bisect the tilt angle to the first contact with the target; None if it never touches."""
        # Standing slab: its long side (x of the flat box) goes up, its thickness faces the target.
        up_R = np.column_stack([[0, 0, 1.0], np.cross([0, 0, 1.0], outward), -outward])
        pivot = centre + outward * distance  # the inner bottom edge: the one that stays on the table
        pivot[2] = 0.0
        tilt_axis = np.cross(outward, [0, 0, 1.0])
        lo, _ = shape.bounds()

        def pose(angle):
            R = _rot_axis(tilt_axis, angle) @ up_R  # positive: top towards the target
            # The pivot is the slab's inner bottom edge: local (lo.x, ., lo.z + thickness).
            return make_T(R, pivot - R @ np.array([lo[0], 0.0, lo[2] + thickness]))

        pts, _ = sample_surface(shape.parts, SURFACE_SAMPLES, np.random.default_rng(0))
        touching = lambda a: target.signed_distance(apply(pose(a), pts)).min() < CLEARANCE_M  # noqa: E731
        if touching(0.0) or not touching(np.radians(40)):
            return None
        a, b = 0.0, np.radians(40)
        for _ in range(25):
            mid = 0.5 * (a + b)
            a, b = (a, mid) if touching(mid) else (mid, b)
        return pose(a)

    # --- clutter ----------------------------------------------------------------------

    def place_clutter(self, target: SimObject, k: int) -> None:
        """A box, can or distractor close to the target; redrawn when it will not fit.

        The spread grows with every failed try, so the packing stays dense but
        always has room to fall back on.
        """
        centre = target.T_world_object[:2, 3]
        shape = None
        for attempt in range(PLACEMENT_TRIES):
            if attempt % REDRAW_EVERY == 0:
                kinds = CATEGORIES if self.rng.random() < DISTRACTOR_FRACTION else CLUTTER_KINDS
                shape = make_shape(str(self.rng.choice(kinds)), self.rng)
            spread = CLUTTER_SPREAD_M * (1.0 + attempt / REDRAW_EVERY)
            xy = centre + self.rng.normal(0, spread, 2)
            T = make_T(_rot_z(self.rng.uniform(-np.pi, np.pi)), [xy[0], xy[1], 0.0])
            if self.fits(f"clutter_{k}", shape, T):
                self.add(f"clutter_{k}", "clutter", shape, T)
                return
        raise SceneError(
            f"could not place clutter object {k + 1} of {self.sim.clutter_count} without touching the others "
            f"after {PLACEMENT_TRIES} tries; reduce simulation.clutter_count or enlarge simulation.placement_region"
        )


def generate_scene(sim: SimulationConfig, table: Table, seed: int | None = None) -> World:
    """Build a world from the simulation config; the same seed gives the same world."""
    seed = sim.seed if seed is None else seed
    if seed < 0:
        raise SceneError(f"seed={seed}: seeds must be >= 0")
    builder = SceneBuilder(sim, table, np.random.default_rng(seed))
    target = builder.place_target()
    for k in range(sim.leaning_on_target):
        builder.place_leaning(target, k)
    for k in range(sim.resting_on_target):
        builder.place_resting(target, k)
    for k in range(sim.clutter_count):
        builder.place_clutter(target, k)
    return World(builder.objects, seed)
