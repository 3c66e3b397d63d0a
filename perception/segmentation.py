"""Top-view segmentation: the table plane and the object instances on it.

From one RGB-D frame, its camera pose ``T_world_camera`` and a target mask:
1. back-project the depth into a world-frame cloud (``perception.cloud``);
2. fit the table plane by RANSAC (seeded, so the same frame gives the same plane);
3. keep the points higher than ``min_height_m`` above it; the target's are those in
   the target mask, the rest are clustered over the image grid: neighbouring pixels
   join when their points lie within ``cluster_radius_m`` and their chromaticity
   (colour / sum, which shading does not change) within ``colour_tolerance``;
4. describe every object (``ObjectObservation``): cloud, centroid, top-view oriented
   box, height above the table (of its 3x3-median heights: depth noise alone lifts the raw
   99th percentile by 2-3 sigma) and convex footprint; an object whose pixels ring the
   target's mask and lie nearer the camera covers the target (``covers_target``).
The target's depth counts only where it returns a surface (``surface_patches``): glass
shows the table behind it or a scatter of glass/background mixes. A target with too
little depth (transparent) is placed from its mask instead: its
pixels' rays meet the table plane there, and its height stays unknown (NaN). Other
objects without depth are found the same way (``unseen_objects``).
"""

from dataclasses import dataclass, field

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from config.schema import DeclutterConfig
from core.errors import PerceptionError
from core.transforms import apply
from perception.cloud import _normalised, depth_to_cloud
from perception.transparency import surface_patches
from core.polygons import convex_footprint

TOP_PERCENTILE = 99.0  # an object's top: robust to a few noisy points (after the 3x3 median, _smoothed_heights)
BOTTOM_PERCENTILE = 5.0  # the lowest of its seen surface, as robustly (what lies under it is lower still)
FLAT_BAND_M = 0.003  # a flat top's points lie within this of its level (depth noise at the top view's range)
UNSEEN_MAX_HEIGHT_M = 0.30  # an object without depth stands at most this tall (the cell's tallest objects)
OCCLUSION_RING_PX = 2  # how far around the target's mask an occluder's pixels are looked for
OCCLUSION_MIN_PX = 3
TABLE_TINT_TOLERANCE = 0.5  # of colour_tolerance: a transparent object's tint over the table
TOP_BAND_M = 0.01  # the target's returns this close to its top give its body's axis
MIN_TARGET_DEPTH_POINTS = 3  # a mostly covered target is still placed from the sliver that shows


@dataclass(frozen=True)
class TablePlane:
    """``normal . p + offset = 0`` (world frame, unit normal pointing up); ``inliers``: supporting points."""

    normal: np.ndarray
    offset: float
    inliers: int

    def height(self, points: np.ndarray) -> np.ndarray:
        """Signed height (m) of world points above the plane."""
        return points @ self.normal + self.offset


@dataclass
class ObjectObservation:
    """One object seen from the top view (world frame, m).

    ``pixels``: (N, 2) row, col of its points (or of its mask, without depth);
    ``obb_centre``/``obb_axes`` (columns x, y, z)/``obb_half_extents``: the oriented
    box, upright, from the table to the top; ``height_m``: top above the table
    (NaN when unknown); ``footprint``: convex polygon (K, 2) in world xy.
    """

    name: str
    is_target: bool
    points: np.ndarray
    pixels: np.ndarray
    centroid: np.ndarray
    obb_centre: np.ndarray
    obb_axes: np.ndarray
    obb_half_extents: np.ndarray
    height_m: float
    footprint: np.ndarray
    has_depth: bool = True
    covers_target: bool = False  # borders the target's mask in the image and is nearer the camera there
    bottom_m: float = float("nan")  # lowest of its seen surface above the table (m): anything it lies on is lower
    level_m: float = float("nan")  # the level most of its seen surface lies at, above the table (m)
    flat_share: float = 0.0  # share of its points within FLAT_BAND_M of level_m: near 1 for a flat top
    keep_out: np.ndarray | None = None  # without depth: (K, 2) world xy where it may stand, whatever its height


@dataclass
class Segmentation:
    """The table, the target (None when the mask found nothing usable) and the other objects."""

    plane: TablePlane
    target: ObjectObservation | None
    objects: list[ObjectObservation]
    target_mask_pixels: int
    target_depth_pixels: int
    image_shape: tuple[int, int] = (0, 0)
    notes: list[str] = field(default_factory=list)
    target_surface: np.ndarray | None = None  # (H, W) bool: target mask pixels whose depth lies above the table
    target_axis_xy: np.ndarray | None = None  # (2,) world m: its body's vertical axis (``_body_axis_xy``)

    @property
    def all_objects(self) -> list[ObjectObservation]:
        return ([self.target] if self.target is not None else []) + self.objects


def fit_table_plane(points: np.ndarray, *, threshold_m: float, iterations: int, seed: int = 0,
                    max_tilt_rad: float = 0.35) -> TablePlane:
    """RANSAC plane through the most points within ``threshold_m``, normal within ``max_tilt_rad`` of world z."""
    if len(points) < 3:
        raise PerceptionError(f"the top view has {len(points)} depth points; the table plane needs at least 3 "
                              "(is the camera pointed at the table?)")
    rng = np.random.default_rng(seed)
    sample = points[rng.choice(len(points), min(len(points), 20000), replace=False)]
    best, best_count = None, -1
    for _ in range(iterations):
        a, b, c = sample[rng.choice(len(sample), 3, replace=False)]
        n = np.cross(b - a, c - a)
        norm = np.linalg.norm(n)
        if norm < 1e-12:
            continue
        n = n / norm * np.sign(n[2] or 1.0)
        if np.arccos(min(1.0, abs(n[2]))) > max_tilt_rad:
            continue
        count = int(np.count_nonzero(np.abs(sample @ n - n @ a) < threshold_m))
        if count > best_count:
            best, best_count = (n, -n @ a), count
    if best is None:
        raise PerceptionError("no horizontal plane found in the top view; check the camera pose and the table")
    n, d = best
    inliers = points[np.abs(points @ n + d) < threshold_m]
    centre = inliers.mean(axis=0)
    _, _, vt = np.linalg.svd(inliers - centre, full_matrices=False)  # least-squares refinement
    n = vt[2] * np.sign(vt[2][2] or 1.0)
    return TablePlane(n, float(-n @ centre), len(inliers))


def cluster_on_grid(pixels: np.ndarray, points: np.ndarray, colours: np.ndarray, image_shape, *,
                    radius_m: float, colour_tolerance: float) -> np.ndarray:
    """Connected components over 8-neighbouring pixels; returns a label per point."""
    h, w = image_shape
    index = np.full((h, w), -1, np.int64)
    index[pixels[:, 0], pixels[:, 1]] = np.arange(len(pixels))
    chroma = colours.astype(float) / np.maximum(colours.astype(float).sum(axis=1, keepdims=True), 1.0)
    rows, cols = [], []
    for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
        c0, c1 = max(0, -dc), w - max(0, dc)
        a = index[0:h - dr, c0:c1].ravel()
        b = index[dr:h, c0 + dc:c1 + dc].ravel()
        both = (a >= 0) & (b >= 0)
        a, b = a[both], b[both]
        near = np.linalg.norm(points[a] - points[b], axis=1) < radius_m
        alike = np.abs(chroma[a] - chroma[b]).max(axis=1) < colour_tolerance
        rows.append(a[near & alike])
        cols.append(b[near & alike])
    r, c = np.concatenate(rows), np.concatenate(cols)
    graph = coo_matrix((np.ones(len(r)), (r, c)), shape=(len(points), len(points)))
    return connected_components(graph, directed=False)[1]


def describe(name: str, points: np.ndarray, pixels: np.ndarray, plane: TablePlane, *, is_target: bool = False,
             has_depth: bool = True, height_m: float | None = None) -> ObjectObservation:
    """An observation from an object's world points: footprint, upright oriented box, height."""
    if height_m is None:
        smooth = _smoothed_heights(plane.height(points), pixels)
        height, bottom = (float(v) for v in np.percentile(smooth, [TOP_PERCENTILE, BOTTOM_PERCENTILE]))
        level, share = flat_level(smooth)
    else:
        height = level = bottom = height_m
        share = 0.0
    footprint = convex_footprint(points[:, :2])
    yaw, centre_xy, half_xy = min_area_rectangle(footprint)
    c, s = np.cos(yaw), np.sin(yaw)
    axes = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    top = height if np.isfinite(height) else 0.0
    return ObjectObservation(name, is_target, points, pixels, points.mean(axis=0),
                             np.array([centre_xy[0], centre_xy[1], top / 2]), axes,
                             np.array([half_xy[0], half_xy[1], top / 2]), height, footprint, has_depth,
                             bottom_m=bottom, level_m=level, flat_share=share)


def flat_level(heights: np.ndarray, band_m: float = FLAT_BAND_M) -> tuple[float, float]:
    """(level, share): the height (m) with the most points within ``band_m`` of it (the mean of those points)
    and their share of all. A flat top is one level with a share near 1, even where a specular patch
    reads a few cm deeper; a tilted or rounded surface spreads over many."""
    h = np.sort(np.asarray(heights, float))
    if not len(h):
        return float("nan"), 0.0
    end = np.searchsorted(h, h + 2 * band_m, side="right")
    best = int(np.argmax(end - np.arange(len(h))))
    inliers = h[best:end[best]]
    return float(inliers.mean()), len(inliers) / len(h)


def _smoothed_heights(heights: np.ndarray, pixels: np.ndarray) -> np.ndarray:
    """The heights (m) after a median over each pixel's 3x3 neighbours in the object (pixel grid of any
    stride): the median keeps a rim a few pixels wide but not single noisy returns; an object's top is
    their TOP_PERCENTILE, the lowest of its seen surface their BOTTOM_PERCENTILE."""
    rows = np.unique(pixels[:, 0])
    step = int(np.diff(rows).min()) if len(rows) > 1 else 1
    grid = (pixels - pixels.min(axis=0)) // step
    image = np.full(tuple(grid.max(axis=0) + 3), np.nan)
    image[grid[:, 0] + 1, grid[:, 1] + 1] = heights
    h, w = image.shape
    stack = [image[1 + dr:h - 1 + dr, 1 + dc:w - 1 + dc] for dr in (-1, 0, 1) for dc in (-1, 0, 1)]
    smooth = np.nanmedian(np.stack(stack)[:, grid[:, 0], grid[:, 1]], axis=0)
    return smooth


def min_area_rectangle(footprint: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """(yaw rad, centre (2,), half extents (2,)) of the smallest rectangle around a convex polygon."""
    if len(footprint) < 2:
        centre = footprint.mean(axis=0) if len(footprint) else np.zeros(2)
        return 0.0, centre, np.zeros(2)
    best = None
    for i in range(len(footprint)):
        edge = footprint[(i + 1) % len(footprint)] - footprint[i]
        yaw = float(np.arctan2(edge[1], edge[0]))
        c, s = np.cos(yaw), np.sin(yaw)
        local = footprint @ np.array([[c, -s], [s, c]])  # coordinates along (edge, normal)
        lo, hi = local.min(axis=0), local.max(axis=0)
        area = float(np.prod(hi - lo))
        if best is None or area < best[0]:
            mid = (lo + hi) / 2
            best = (area, yaw, np.array([c * mid[0] - s * mid[1], s * mid[0] + c * mid[1]]), (hi - lo) / 2)
    return best[1], best[2], best[3]


def _keep_out(pixels: np.ndarray, K: np.ndarray, T_world_camera: np.ndarray, plane: TablePlane,
              distortion=None) -> np.ndarray:
    """Convex world-xy region an object without depth may occupy: its pixels' rays from the table plane
    up to UNSEEN_MAX_HEIGHT_M (a tall glass's top pixels meet the table well beyond its base, so the rays'
    table points alone misplace it)."""
    low = _rays_on_plane(pixels, K, T_world_camera, plane, distortion)
    origin = T_world_camera[:3, 3]
    up = (origin - low) * (UNSEEN_MAX_HEIGHT_M / max(plane.height(origin[None])[0], 1e-3))
    return convex_footprint(np.vstack([low[:, :2], (low + up)[:, :2]]))


def _rays_on_plane(pixels: np.ndarray, K: np.ndarray, T_world_camera: np.ndarray, plane: TablePlane,
                   distortion=None) -> np.ndarray:
    """World points where the rays of pixels (row, col) meet the table plane."""
    x, y = _normalised(pixels[:, 1], pixels[:, 0], K, distortion)
    dirs = np.column_stack([x, y, np.ones(len(pixels))]) @ T_world_camera[:3, :3].T
    origin = T_world_camera[:3, 3]
    t = -(plane.normal @ origin + plane.offset) / (dirs @ plane.normal)
    return origin + dirs * t[:, None]


def segment_top_view(depth: np.ndarray, colour: np.ndarray, K: np.ndarray, depth_scale: float,
                     T_world_camera: np.ndarray, target_mask: np.ndarray, config: DeclutterConfig, *,
                     depth_min_m: float = 0.0, depth_max_m: float = np.inf, distortion=None,
                     instance_mask: np.ndarray | None = None) -> Segmentation:
    """Segment one top view (see the module docstring); ``instance_mask`` (H, W int, 0 = none)
    replaces the clustering when given; ``distortion`` (OpenCV order) is the lens's, removed from rays."""
    if colour is None or colour.shape[:2] != depth.shape:
        raise PerceptionError("the top view needs a colour image registered to its depth image")
    pts, cols, pix = depth_to_cloud(depth, K, depth_scale, depth_min_m=depth_min_m, depth_max_m=depth_max_m,
                                    colour=colour, stride=config.depth_stride, distortion=distortion)
    world = apply(T_world_camera, pts)
    plane = fit_table_plane(world, threshold_m=config.plane_threshold_m, iterations=config.plane_iterations)
    above = plane.height(world) > config.min_height_m
    target_mask = np.zeros(depth.shape, bool) if target_mask is None else np.asarray(target_mask, bool)
    surface, axis_xy = _target_surface(depth, target_mask, K, depth_scale, T_world_camera, plane, config, distortion)
    in_target = surface_patches(surface)[pix[:, 0], pix[:, 1]] & above
    seg = Segmentation(plane, None, [], int(target_mask.sum()), int(in_target.sum()), tuple(depth.shape),
                       target_surface=surface, target_axis_xy=axis_xy)
    seg.target = _target_observation(seg, world[in_target], pix[in_target], target_mask, K, T_world_camera, config,
                                     distortion)
    rest = above & ~target_mask[pix[:, 0], pix[:, 1]]
    if instance_mask is not None:
        labels = instance_mask[pix[rest, 0], pix[rest, 1]].astype(np.int64)
    else:
        labels = cluster_on_grid(pix[rest], world[rest], cols[rest], depth.shape,
                                 radius_m=config.cluster_radius_m, colour_tolerance=config.colour_tolerance)
    keep = [lab for lab in np.unique(labels)
            if np.count_nonzero(labels == lab) >= config.min_cluster_points and (instance_mask is None or lab > 0)]
    keep.sort(key=lambda lab: -np.count_nonzero(labels == lab))
    for k, lab in enumerate(keep):
        sel = labels == lab
        seg.objects.append(describe(f"object_{k + 1}", world[rest][sel], pix[rest][sel], plane))
    table = plane_inliers(world, plane, config)
    seg.objects.extend(unseen_objects(depth, colour, target_mask, seg, world[table], cols[table], K, T_world_camera,
                                      config, distortion))
    _mark_occluders(seg, target_mask, pts[:, 2], pix, in_target)
    return seg


def plane_inliers(world: np.ndarray, plane: TablePlane, config: DeclutterConfig) -> np.ndarray:
    return np.abs(plane.height(world)) < config.plane_threshold_m


def unseen_objects(depth, colour, target_mask, seg: Segmentation, table_points, table_colours, K, T_world_camera,
                   config: DeclutterConfig, distortion=None) -> list[ObjectObservation]:
    """Objects without depth of their own (transparent): pixels over the seen table that belong to no object
    with depth and whose colour is neither that of the nearest such object (a grazing side, a specular
    patch or an invalidated edge keeps its object's colour) nor the table's (a table pixel without depth).
    A transparent object shows the scene behind it tinted, and its depth is holes, the table behind it or
    a scatter of glass/background mixes, so its depth is not used at all."""
    from scipy import ndimage

    if not seg.all_objects or len(table_points) < 3:
        return []
    seen = np.zeros(depth.shape, bool)
    for obs in seg.all_objects:
        if obs.has_depth:
            seen[obs.pixels[:, 0], obs.pixels[:, 1]] = True
    chroma = colour.astype(float) / np.maximum(colour.astype(float).sum(axis=-1, keepdims=True), 1.0)
    _, (ri, ci) = ndimage.distance_transform_edt(~seen, return_indices=True)
    foreign = np.abs(chroma - chroma[ri, ci]).max(axis=-1) > config.colour_tolerance
    table_chroma = np.median(table_colours / np.maximum(table_colours.sum(axis=1, keepdims=True), 1.0), axis=0)
    # Stricter than between objects: a tint over the table shifts its chromaticity less than a new colour.
    not_table = np.abs(chroma - table_chroma).max(axis=-1) > TABLE_TINT_TOLERANCE * config.colour_tolerance
    candidates = ~seen & foreign & not_table & ~target_mask
    labels, n = ndimage.label(candidates)
    lo, hi = table_points[:, :2].min(axis=0), table_points[:, :2].max(axis=0)
    found = []
    for k in range(1, n + 1):
        pixels = np.argwhere(labels == k)
        if len(pixels) < config.min_unseen_pixels:
            continue
        on_plane = _rays_on_plane(pixels.astype(float), K, T_world_camera, seg.plane, distortion)
        if np.mean(np.all((on_plane[:, :2] >= lo) & (on_plane[:, :2] <= hi), axis=1)) < 0.9:
            continue  # beyond the table: background
        obs = describe(f"unseen_{len(found) + 1}", on_plane, pixels, seg.plane, has_depth=False,
                       height_m=float("nan"))
        obs.keep_out = _keep_out(pixels.astype(float), K, T_world_camera, seg.plane, distortion)
        found.append(obs)
    return found


def _mark_occluders(seg: Segmentation, target_mask: np.ndarray, z_cam: np.ndarray, pix: np.ndarray,
                    in_target: np.ndarray) -> None:
    """Objects whose pixels ring the target's mask and lie nearer the camera than the target cover it."""
    if seg.target is None:
        return
    from scipy.ndimage import binary_dilation

    ring = binary_dilation(target_mask, iterations=OCCLUSION_RING_PX) & ~target_mask
    depth_at = np.full(target_mask.shape, np.nan)
    depth_at[pix[:, 0], pix[:, 1]] = z_cam
    target_z = float(np.median(depth_at[pix[in_target, 0], pix[in_target, 1]])) if in_target.any() else np.inf
    for obs in seg.objects:
        on_ring = ring[obs.pixels[:, 0], obs.pixels[:, 1]]
        if np.count_nonzero(on_ring) >= OCCLUSION_MIN_PX:
            if not obs.has_depth:  # no depth to compare: what rings the target may lie over it
                obs.covers_target = True
                continue
            z = depth_at[obs.pixels[on_ring, 0], obs.pixels[on_ring, 1]]
            obs.covers_target = bool(np.nanmedian(z) < target_z)


def _target_surface(depth, target_mask, K, depth_scale, T_world_camera, plane, config, distortion):
    """((H, W) bool, (2,) or None): target mask pixels (full resolution) whose depth lies above the
    table, and the target body's axis from them (``_body_axis_xy``)."""
    pts, _, pix = depth_to_cloud(np.where(target_mask, depth, 0), K, depth_scale, distortion=distortion)
    world = apply(T_world_camera, pts)
    heights = plane.height(world)
    above = heights > config.min_height_m
    returns = np.zeros(depth.shape, bool)
    returns[pix[above, 0], pix[above, 1]] = True
    return returns, _body_axis_xy(world[above], heights[above])


def _body_axis_xy(world: np.ndarray, heights: np.ndarray) -> np.ndarray | None:
    """(2,) world xy of the target body's vertical axis: the middle of the xy extent of its returns
    within TOP_BAND_M of its top (99th percentile of heights), or None without returns. Its rim, cap
    or top face is centred on the axis; its points are not: a top view sees an open container's
    far inner wall most (the median of a mug's points lay 32 mm off its axis), the 3 px patches
    erase its near rim (one or two pixels wide), and a handle or a spout widens its box."""
    if len(heights) < MIN_TARGET_DEPTH_POINTS:
        return None
    top = world[heights >= np.percentile(heights, 99) - TOP_BAND_M, :2]
    return 0.5 * (top.min(axis=0) + top.max(axis=0))


def _target_observation(seg, points, pixels, target_mask, K, T_world_camera, config,
                        distortion=None) -> ObjectObservation | None:
    """The target from its depth points, or from its mask when it has too little depth."""
    if seg.target_mask_pixels < config.min_target_pixels:
        return None
    if len(points) >= MIN_TARGET_DEPTH_POINTS:
        return describe("target", points, pixels, seg.plane, is_target=True)
    seg.notes.append(f"the target has {len(points)} depth points for {seg.target_mask_pixels} mask pixels: "
                     "placed from its mask on the table plane, height unknown")
    mask_pixels = np.argwhere(target_mask)
    on_plane = _rays_on_plane(mask_pixels.astype(float), K, T_world_camera, seg.plane, distortion)
    obs = describe("target", on_plane, mask_pixels, seg.plane, is_target=True, has_depth=False,
                   height_m=float("nan"))
    obs.keep_out = _keep_out(mask_pixels.astype(float), K, T_world_camera, seg.plane, distortion)
    return obs
