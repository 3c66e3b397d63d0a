"""The finger pads' contact mechanics: pressure on sampled face points, spread to taxels.

Each finger face (inner, outer, tip; finger frame of ``config.hand_geometry``) is
sampled every ``sample_pitch_m`` over its whole area. A sample inside an object
presses with ``k x (a_s / a_t) x penetration`` newtons, where ``k`` is the taxel
stiffness (N/m for a taxel-sized patch), ``a_s`` the sample's and ``a_t`` a taxel's
area: a flat press of depth d gives each covered taxel k d, while a thin rod, or a
face edge pushed into a box, still loads the taxels around it. The load is normal to
the pad (into the finger); where the object's surface is slanted to the pad its
tangential part adds shear, capped at ``pad_friction x`` the normal load.

Every sample's force is spread to the taxels of its face by a Gaussian kernel
(``kernel_sigma_m``, the elastomer's spread) normalised so that a uniform press
keeps its total force.
"""

from dataclasses import dataclass

import numpy as np

from config.hand_geometry import TaxelLayout
from config.schema import FingerGeometry
from core.transforms import apply, rotate
from sim_fakes.world.world import World

HEAD_ON_COS = 0.9  # a sample whose nearest surface faces its pad within ~25 deg presses that face
PAD_MARCH_MAX_M = 0.005  # deeper along the pad's normal than this, the sample ran in another way
PAD_MARCH_STEPS = 12
PAD_MARCH_TOLERANCE_M = 1e-4
FACE_NORMALS = {"inner": np.array([0.0, 1.0, 0.0]), "outer": np.array([0.0, -1.0, 0.0]), "tip": np.array([0.0, 0.0, 1.0])}


@dataclass(frozen=True)
class PadSamples:
    """Sample points on a finger's faces (finger frame), their face and outward normal."""

    points: np.ndarray  # (S,3)
    normals: np.ndarray  # (S,3)
    face: np.ndarray  # (S,) face names
    area_m2: float  # per sample


def pad_samples(finger: FingerGeometry, pitch_m: float, faces=("inner", "outer", "tip")) -> PadSamples:
    """Samples over whole faces (finger frame), so loads off the taxel grid and at the face edges count."""
    half = np.array([finger.width / 2, finger.thickness / 2, finger.length / 2])
    pts, nrm, names = [], [], []
    for face in faces:
        if face == "tip":
            u, v = np.arange(-half[0], half[0] + 1e-9, pitch_m), np.arange(-2 * half[1], 1e-9, pitch_m)
            uu, vv = np.meshgrid(u, v, indexing="ij")
            p = np.column_stack([uu.ravel(), vv.ravel(), np.full(uu.size, half[2])])
        else:
            u, v = np.arange(-half[0], half[0] + 1e-9, pitch_m), np.arange(-half[2], half[2] + 1e-9, pitch_m)
            uu, vv = np.meshgrid(u, v, indexing="ij")
            y = 0.0 if face == "inner" else -2 * half[1]
            p = np.column_stack([uu.ravel(), np.full(uu.size, y), vv.ravel()])
        pts.append(p)
        nrm.append(np.tile(FACE_NORMALS[face], (len(p), 1)))
        names += [face] * len(p)
    return PadSamples(np.vstack(pts), np.vstack(nrm), np.array(names), pitch_m ** 2)


@dataclass(frozen=True)
class PadLoad:
    """Per-sample forces on the finger (finger frame, N) and the object each sample presses (-1: none)."""

    forces: np.ndarray  # (S,3)
    owner: np.ndarray  # (S,)
    depth_m: np.ndarray  # (S,)


def pad_load(world: World, T_world_finger: np.ndarray, samples: PadSamples, *, k_sample: float, friction: float,
             skip: tuple[str, ...] = ()) -> PadLoad:
    """Forces on the sampled faces at one finger pose; ``k_sample`` is N/m per sample."""
    pts = apply(T_world_finger, samples.points)
    sdf, owner = world.signed_distance(pts, skip=skip, max_distance_m=0.0)
    inside = sdf < 0
    forces = np.zeros((len(pts), 3))
    depth = np.where(inside, -sdf, 0.0)
    if inside.any():
        idx = np.flatnonzero(inside)
        grad = np.zeros((len(idx), 3))
        back = -rotate(T_world_finger, samples.normals[idx])  # world: the way out, back into the finger
        for index in np.unique(owner[idx]):
            mine = owner[idx] == index
            obj = world.objects[index]
            grad[mine] = obj.surface_normals(pts[idx[mine]])
            depth[idx[mine]] = _pad_penetration(obj, pts[idx[mine]], depth[idx[mine]], grad[mine], back[mine])
        n_obj = rotate(np.linalg.inv(T_world_finger), grad)
        magnitude = k_sample * depth[idx]
        into = -samples.normals[idx]
        # The elastomer carries the load along the pad's normal; the surface's slant adds shear
        # (its tangential part), which friction caps at pad_friction x the normal load.
        tangential = n_obj - into * np.einsum("ij,ij->i", n_obj, into)[:, None]
        size = np.linalg.norm(tangential, axis=1)
        shear = tangential * (np.minimum(size, friction) / np.maximum(size, 1e-12))[:, None]
        forces[idx] = (into + shear) * magnitude[:, None]
    return PadLoad(forces, np.where(inside, owner, -1), depth)


def kernel_weights(layout: TaxelLayout, pads, samples: PadSamples, sigma_m: float) -> np.ndarray:
    """(N_taxels, S) weights spreading each sample's force to the taxels of its face."""
    W = np.zeros((layout.count, len(samples.points)))
    faces = {p.name: p for p in pads}
    for k, name in enumerate(layout.pad_names):
        pad = faces[name]
        taxels = layout.pad_taxels(name)
        mine = samples.face == pad.face
        d2 = ((layout.positions[taxels, None, :] - samples.points[None, mine, :]) ** 2).sum(axis=-1)
        # Normalised to the sum of the kernel over an infinite grid of this pitch: a uniform press is conserved.
        W[np.ix_(taxels, np.flatnonzero(mine))] = np.exp(-0.5 * d2 / sigma_m ** 2) * pad.pitch_m ** 2 / (
            2 * np.pi * sigma_m ** 2)
    return W


def _pad_penetration(obj, points: np.ndarray, nearest_m: np.ndarray, normals: np.ndarray,
                     back: np.ndarray) -> np.ndarray:
    """How far (m) each pad sample inside ``obj`` is pressed in: along the pad's normal (``back``, world,
    the way out), where the nearest surface faces another way.

    A sample pressed into an edge lies nearer the edge's other face than the face it pressed: a 4 mm
    lid's edge pinched 3 mm deep read at most 1-2 mm however hard the jaws closed, never built the
    set force, and the jaws slid over it. A sample whose way out along the pad's normal is longer than
    ``PAD_MARCH_MAX_M`` (a finger's inner face run into the table from above) keeps its nearest-surface
    depth, as does one pressing a face head-on (``HEAD_ON_COS``)."""
    out = nearest_m.copy()
    oblique = np.einsum("ij,ij->i", normals, back) < HEAD_ON_COS
    if oblique.any():
        along = obj.exit_distances(points[oblique], back[oblique], max_m=PAD_MARCH_MAX_M, steps=PAD_MARCH_STEPS,
                                   tolerance_m=PAD_MARCH_TOLERANCE_M)
        out[oblique] = np.where(np.isfinite(along), np.maximum(along, nearest_m[oblique]), nearest_m[oblique])
    return out
