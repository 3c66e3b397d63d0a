"""I_t(p): the interaction type of every model point in one frame.

Steps (docs/tactile_log.md): crop the frame's cloud around the posed model, drop the
support plane, subtract the posed model (S_sub), cluster S_sub into segments, call the
segments nearest the hand keypoints "human" and the rest "object"; then for every
model point p with q = NN(p, S_sub): grasped when |q - p| < th and q is human, L(c_q, M_t)
when q is an object, none otherwise.
"""

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from core.clusters import euclidean_clusters
from core.errors import PerceptionError
from core.transforms import apply

from .relation import Silhouette, relation
from .segments import above_support, crop_sphere, human_segments, subtract_model, voxel_downsample
from .types import GRASPED, NONE


@dataclass(frozen=True)
class LogParams:
    """Thresholds of the labelling (m unless named otherwise)."""

    th: float = 0.03                # contact distance from a model point to its nearest segment point
    subtract_radius: float = 0.012  # scene points this close to the posed model are the object itself
    cluster_radius: float = 0.015   # Euclidean clustering link distance
    min_segment: int = 8            # points; smaller segments are noise
    voxel: float = 0.004            # downsampling of the cropped cloud
    crop_margin: float = 0.15       # cloud kept within the model's bounding radius plus this
    support_margin: float = 0.006   # points this close above the support plane belong to it (~3 sigma of depth noise)
    keypoint_max_dist: float = 0.015  # a keypoint names the segment it lies on, within this
    silhouette_cell: float = 0.01   # raster of the gravity projection
    bottom_band: float = 0.01       # an object's bottom layer: a centroid up to here is under it

    def __post_init__(self):
        for name, value in vars(self).items():
            if not value > 0:
                raise PerceptionError(f"LogParams.{name}={value!r}; it must be positive")


@dataclass(frozen=True)
class FrameLabels:
    """One frame's labelling: a type per model point and the segments behind it."""

    types: np.ndarray          # (N,) uint8 type codes, model point order
    segments: np.ndarray       # (K,3) S_sub points (camera frame, m)
    segment_id: np.ndarray     # (K,) segment of each S_sub point, -1 = noise
    human: frozenset           # ids of the human segments
    segment_types: dict        # segment id -> type code (GRASPED for human ones)


def scene_points(cloud: np.ndarray, posed_surface: np.ndarray, gravity: np.ndarray, params: LogParams) -> np.ndarray:
    """The frame's points near the object, above the support, without the object (S_sub).

    ``posed_surface`` is the posed model, densely sampled: a sparse model leaves gaps
    wider than ``subtract_radius`` on large objects, and their own points would survive.
    """
    centre = posed_surface.mean(axis=0)
    radius = float(np.linalg.norm(posed_surface - centre, axis=1).max()) + params.crop_margin
    near = voxel_downsample(cloud[crop_sphere(cloud, centre, radius)], params.voxel)
    near = near[above_support(near, gravity, params.support_margin)]
    return near[subtract_model(near, posed_surface, params.subtract_radius)]


def label_frame(model: np.ndarray, T_camera_object: np.ndarray, cloud: np.ndarray, gravity: np.ndarray,
                hand_points: np.ndarray | None = None, params: LogParams = LogParams(),
                surface: np.ndarray | None = None) -> FrameLabels:
    """Types of the model points ``model`` (object frame) in a frame with cloud ``cloud``.

    ``cloud`` (camera frame, m), ``T_camera_object`` the tracked pose, ``gravity`` the
    unit gravity direction in the camera frame, ``hand_points`` the 3D hand keypoints
    (camera frame) or None when no hand is known in this frame. ``surface`` (object
    frame) is a denser sampling of the model for the subtraction (default: ``model``).
    """
    g = np.asarray(gravity, float)
    if g.shape != (3,) or not np.isclose(np.linalg.norm(g), 1.0, atol=1e-3):
        raise PerceptionError(f"gravity {g.tolist()} must be a unit 3-vector in the camera frame")
    posed = apply(T_camera_object, np.asarray(model, float))
    dense = posed if surface is None else apply(T_camera_object, np.asarray(surface, float))
    sub = scene_points(np.asarray(cloud, float).reshape(-1, 3), dense, g, params)
    seg = euclidean_clusters(sub, params.cluster_radius, params.min_segment)
    human = human_segments(sub, seg, hand_points, params.keypoint_max_dist)
    seg_types = _segment_types(sub, seg, human, Silhouette.of(dense, g, params.silhouette_cell), params.bottom_band)
    types = np.full(len(posed), NONE, np.uint8)
    kept = seg >= 0
    if kept.any():
        d, i = cKDTree(sub[kept]).query(posed, distance_upper_bound=params.th)
        hit = np.isfinite(d)
        lut = np.array([seg_types[s] for s in range(seg.max() + 1)], np.uint8)
        types[hit] = lut[seg[kept][i[hit]]]
    return FrameLabels(types, sub, seg, frozenset(human), seg_types)


def _segment_types(points: np.ndarray, seg: np.ndarray, human: set, silhouette: Silhouette, band: float) -> dict:
    """Type of every segment: GRASPED for human segments, L(centroid) for the others."""
    count = int(seg.max()) + 1 if len(seg) and seg.max() >= 0 else 0
    if count == 0:
        return {}
    kept = seg >= 0
    sums = np.zeros((count, 3))
    np.add.at(sums, seg[kept], points[kept])
    centroids = sums / np.bincount(seg[kept], minlength=count)[:, None]
    rel = relation(centroids, silhouette, band)
    return {s: (GRASPED if s in human else int(rel[s])) for s in range(count)}
