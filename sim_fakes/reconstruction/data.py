"""Training and evaluation data for the reconstruction network, from the procedural shapes.

Every sample is one category instance (random parameters and per-axis scale,
``sim_fakes.world.make_shape``) standing upright on the table at a random yaw
and position, seen the way the cell sees it after exploration, normalised the
way the cell normalises its input (``perception.reconstruction.canonical``):

* camera views: ``views`` directions on the hemisphere of radius 0.55 m
  (elevation 10-60 deg) within +-60 deg of one main azimuth (one side seen).
  A view keeps the front-most surface sample per 5 mm pixel (a point z-buffer
  on dense surface samples, self-occlusion included), drops grazing points,
  cuts 0-3 holes of 1-3 cm (specular patches, occluding clutter) and adds
  depth noise (1.5 mm along the ray, 0.5 mm across).
* touches: a contact patch of up to 12 points within 1 cm of the first surface
  point hit from a random approach direction (biased to the unseen side when
  there are views), 1 mm noise, never on the bottom 1 cm (the table).

Surface samples of each instance are drawn once (``InstancePool``); the views,
touches, poses and noise are drawn per sample, so the stream is on the fly and
repeats exactly for a seed. Instance seeds are derived from (seed, split,
category, index): the splits ``train``, ``val``, ``bench`` and ``test`` never
share an instance.
"""

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import minimum_filter

from core.transforms import apply, make_T
from sim_fakes.world import CATEGORIES, make_shape, sample_surface

DATA_VERSION = 1  # bump when the generator's output changes; recorded in checkpoints
SPLITS = {"train": 0, "val": 1, "bench": 2, "test": 3}
POOL_SAMPLES = 6144       # surface samples per instance (about 4 mm apart)
TARGET_POINTS = 1024      # ground-truth points per training sample (fresh subset each time)
VIEW_RADIUS_M = 0.55
PIXEL_M = 0.005
OCCLUSION_TOL_M = 0.004 + 2 * PIXEL_M  # a steep wall changes depth ~1 pixel per pixel
GRAZING_COS = 0.15        # depth cameras lose points seen edge-on
DEPTH_NOISE_M, LATERAL_NOISE_M = 0.0015, 0.0005
TOUCH_RADIUS_M, TOUCH_POINTS, TOUCH_NOISE_M = 0.01, 12, 0.001
TABLE_CLEARANCE_M = 0.01


@dataclass(frozen=True)
class Budget:
    """What exploration gathered: camera views and touches."""

    views: int
    touches: int


VISUO_TACTILE = Budget(views=3, touches=5)   # the seed's budget for an opaque target
TOUCH_ONLY = Budget(views=0, touches=20)     # a transparent target: views see nothing


@dataclass(frozen=True, eq=False)
class Instance:
    """One drawn object: category, dense surface samples and normals (object frame, m)."""

    category: str
    surface: np.ndarray   # (POOL_SAMPLES,3)
    normals: np.ndarray   # (POOL_SAMPLES,3)


@dataclass(frozen=True, eq=False)
class Sample:
    """A partial observation of an instance and its truth, in world and normalised frames."""

    category: str
    input_world: np.ndarray    # (N,3) m
    truth_world: np.ndarray    # (M,3) m, surface samples of the whole instance
    T_world_object: np.ndarray


def instance_seed(seed: int, split: str, category: str, index: int) -> np.random.SeedSequence:
    """The seed of one instance; distinct splits give disjoint instance streams."""
    return np.random.SeedSequence([int(seed), SPLITS[split], CATEGORIES.index(category), int(index)])


def make_instance(seed: int, split: str, category: str, index: int,
                  samples: int = POOL_SAMPLES) -> Instance:
    return make_instance_and_truth(seed, split, category, index, samples)[0]


def make_instance_and_truth(seed: int, split: str, category: str, index: int,
                            samples: int = POOL_SAMPLES, truth_points: int = 0
                            ) -> tuple[Instance, np.ndarray]:
    """The instance and ``truth_points`` further surface samples drawn independently of
    the ones observations come from (object frame, m): the benchmark's ground truth."""
    rng = np.random.default_rng(instance_seed(seed, split, category, index))
    shape = make_shape(category, rng)
    surface, normals = sample_surface(shape.parts, samples, rng)
    truth = sample_surface(shape.parts, truth_points, rng)[0] if truth_points else np.empty((0, 3))
    return Instance(category, surface.astype(np.float32), normals.astype(np.float32)), truth


def visible(points: np.ndarray, normals: np.ndarray, toward: np.ndarray) -> np.ndarray:
    """Indices of the points seen from far along unit ``toward`` (object frame).

    Orthographic point z-buffer: per pixel the nearest depth, spread to the 3x3
    neighbourhood so that a back surface cannot leak through gaps between the
    front samples (the tolerance allows for the depth slope of a steep wall
    across two pixels); back-facing and grazing points are dropped (also the
    inner face of a thin wall); one point (the nearest) per pixel is kept.
    """
    toward = toward / np.linalg.norm(toward)
    u = np.cross(toward, [0.0, 0.0, 1.0] if abs(toward[2]) < 0.9 else [1.0, 0.0, 0.0])
    u /= np.linalg.norm(u)
    v = np.cross(toward, u)
    depth = -(points @ toward)
    iu = np.floor(points @ u / PIXEL_M).astype(np.int64)
    iv = np.floor(points @ v / PIXEL_M).astype(np.int64)
    iu -= iu.min() - 1
    iv -= iv.min() - 1
    shape = (iu.max() + 2, iv.max() + 2)
    key = iu * shape[1] + iv
    zbuf = np.full(shape[0] * shape[1], np.inf)
    np.minimum.at(zbuf, key, depth)
    front = minimum_filter(zbuf.reshape(shape), size=3).ravel()
    ok = (depth <= front[key] + OCCLUSION_TOL_M) & (normals @ toward > GRAZING_COS)
    idx = np.flatnonzero(ok)
    order = idx[np.lexsort((depth[idx], key[idx]))]
    _, first = np.unique(key[order], return_index=True)
    return order[first]


def _direction(azimuth: float, elevation: float) -> np.ndarray:
    return np.array([np.cos(elevation) * np.cos(azimuth), np.cos(elevation) * np.sin(azimuth),
                     np.sin(elevation)])


def camera_view(inst: Instance, toward: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """(K,3) object-frame points of one noisy, holed depth view from ``toward``."""
    idx = visible(inst.surface, inst.normals, toward)
    pts = inst.surface[idx].astype(np.float64)
    for _ in range(rng.integers(0, 4)):
        if len(pts) < 20:
            break
        centre = pts[rng.integers(len(pts))]
        pts = pts[np.linalg.norm(pts - centre, axis=1) > rng.uniform(0.01, 0.03)]
    ray = toward / np.linalg.norm(toward)
    noise = rng.normal(0.0, LATERAL_NOISE_M, pts.shape)
    noise += ray * rng.normal(0.0, DEPTH_NOISE_M, (len(pts), 1))
    return pts + noise


def touch_patch(inst: Instance, toward: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """(K<=12,3) object-frame contact points of one touch approaching along -``toward``."""
    idx = visible(inst.surface, inst.normals, toward)
    idx = idx[inst.surface[idx, 2] > TABLE_CLEARANCE_M]
    if len(idx) == 0:
        return np.empty((0, 3))
    centre = inst.surface[rng.choice(idx)].astype(np.float64)
    near = idx[np.linalg.norm(inst.surface[idx] - centre, axis=1) < TOUCH_RADIUS_M]
    pick = rng.choice(near, size=min(TOUCH_POINTS, len(near)), replace=False)
    return inst.surface[pick].astype(np.float64) + rng.normal(0.0, TOUCH_NOISE_M, (len(pick), 3))


def observe(inst: Instance, budget: Budget, rng: np.random.Generator) -> np.ndarray:
    """(N,3) object-frame partial cloud of ``inst`` under ``budget`` (views then touches)."""
    main = rng.uniform(-np.pi, np.pi)
    parts = [camera_view(inst, _direction(main + rng.uniform(-np.pi / 3, np.pi / 3),
                                          np.radians(rng.uniform(10, 60))), rng)
             for _ in range(budget.views)]
    for _ in range(budget.touches):
        # With views, touches go where the camera did not look (what exploration rewards).
        az = main + np.pi + rng.uniform(-np.pi / 2, np.pi / 2) if budget.views else rng.uniform(-np.pi, np.pi)
        parts.append(touch_patch(inst, _direction(az, np.radians(rng.uniform(-15, 45))), rng))
    pts = np.concatenate([np.empty((0, 3))] + parts)
    if len(pts) < 8:  # a degenerate draw (all views holed away): fall back to one clean view
        pts = inst.surface[visible(inst.surface, inst.normals, _direction(main, 0.5))].astype(np.float64)
    return pts


def sample(inst: Instance, budget: Budget, rng: np.random.Generator,
           truth_points: int | None = TARGET_POINTS) -> Sample:
    """One world-frame observation: the instance upright at a random yaw and table position."""
    yaw = rng.uniform(-np.pi, np.pi)
    c, s = np.cos(yaw), np.sin(yaw)
    T = make_T(np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]]), [*rng.uniform(-0.05, 0.05, 2), 0.0])
    observed = observe(inst, budget, rng)
    truth = inst.surface if truth_points is None else \
        inst.surface[rng.choice(len(inst.surface), truth_points, replace=False)]
    return Sample(inst.category, apply(T, observed), apply(T, truth.astype(np.float64)), T)


def random_budget(rng: np.random.Generator) -> Budget:
    """Training budgets around the cell's: 1-3 views + 0-8 touches, or 10-25 touches only."""
    if rng.random() < 0.3:
        return Budget(0, int(rng.integers(10, 26)))
    return Budget(int(rng.integers(1, 4)), int(rng.integers(0, 9)))


def resample(points: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """Exactly ``n`` rows of ``points``: a random subset, or with repeats when fewer."""
    return points[rng.choice(len(points), n, replace=len(points) < n)]
