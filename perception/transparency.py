"""The seed's transparency heuristic, from one top view.

The target's box in the colour image (its mask's pixels) against the box of the
mask pixels that have valid depth: an opaque target returns depth almost
everywhere it is seen, so the boxes agree (IoU near 1); a transparent one returns
none of its own (glass shows the table behind it, or a scatter of glass/background
mixes: neither counts), a specular one loses patches, so the IoU drops. Below the threshold the
target is called transparent (or specular), and exploration should trust touches
over views, unless a good share of its mask still returns connected surface
(``OPAQUE_SURFACE_SHARE``): a covered opaque target's visible mask is split by what lies on
it, and its parts near the table (a wine glass's stem and foot) read as table, so the box of
its surfaces covers only its top (IoU 0.29 and 0.34 on two opaque targets of the pipeline
benchmark, with 63 % and 31 % of their masks returning surface; glass: 0 %).
"""

from dataclasses import dataclass

import numpy as np

from core.errors import PerceptionError

SURFACE_PATCH_PX = 3  # the target's points: its depth in patches this wide
SURFACE_MIN_PX = 9  # transparency: a connected surface this large at least ...
SURFACE_MIN_SHARE = 0.15  # ... and this share of the target's mask (glass's largest mixed-return cluster: ~2-13 %)
# A target whose mask returns connected surface over this share is not transparent, whatever its boxes
# say (glass: 0 in 9 scenes; opaque and specular targets: 0.31-0.85 in 15).
OPAQUE_SURFACE_SHARE = 0.25


@dataclass(frozen=True)
class TransparencyResult:
    """Boxes are (u_min, v_min, u_max, v_max) px, inclusive; ``depth_box`` None without depth."""

    iou: float
    transparent: bool
    colour_box: tuple[int, int, int, int]
    depth_box: tuple[int, int, int, int] | None
    threshold: float
    surface_share: float = 0.0  # of the mask's pixels, those in connected surfaces

    def to_json(self) -> dict:
        return {"iou": round(self.iou, 4), "transparent": self.transparent, "threshold": self.threshold,
                "surface_share": round(self.surface_share, 4),
                "colour_box_px": list(self.colour_box), "depth_box_px": None if self.depth_box is None
                else list(self.depth_box)}


def mask_box(mask: np.ndarray) -> tuple[int, int, int, int] | None:
    rows, cols = np.nonzero(mask)
    if not len(rows):
        return None
    return int(cols.min()), int(rows.min()), int(cols.max()), int(rows.max())


def box_iou(a, b) -> float:
    """IoU of two inclusive pixel boxes; 0 when either is None."""
    if a is None or b is None:
        return 0.0
    iw = min(a[2], b[2]) - max(a[0], b[0]) + 1
    ih = min(a[3], b[3]) - max(a[1], b[1]) + 1
    inter = max(iw, 0) * max(ih, 0)
    area = lambda r: (r[2] - r[0] + 1) * (r[3] - r[1] + 1)  # noqa: E731
    return inter / float(area(a) + area(b) - inter)


def surface_patches(returns: np.ndarray) -> np.ndarray:
    """Pixels (H, W bool) of ``returns`` that lie in patches of at least SURFACE_PATCH_PX squared: a
    morphological opening. The target's points keep these: it drops the flying pixels along its
    silhouette and glass's scattered glass/background mixes (a real ToF camera's multipath through it)."""
    from scipy.ndimage import binary_opening

    square = np.ones((SURFACE_PATCH_PX, SURFACE_PATCH_PX), bool)
    return binary_opening(np.asarray(returns, bool), structure=square)


def connected_surface(returns: np.ndarray, region_px: int) -> np.ndarray:
    """Pixels (H, W bool) of ``returns`` in connected surfaces: 8-connected regions of at least
    SURFACE_MIN_PX pixels and SURFACE_MIN_SHARE of ``region_px`` (the target mask's size).

    A surface returns depth in connected regions, thin ones included: a cup's rim seen from above
    is a ring one or two pixels wide (an opening erases it) around a floor that reads near the
    table. Glass returns its glass/background mixes at a sparse scatter (~20 % of its pixels
    here), whose largest 8-connected cluster stays a few per cent of the region (below the
    site-percolation density of 0.41, clusters stay small).
    """
    from scipy.ndimage import label

    returns = np.asarray(returns, bool)
    labels, count = label(returns, structure=np.ones((3, 3), bool))
    if not count:
        return returns
    keep = np.bincount(labels.ravel()) >= max(SURFACE_MIN_PX, SURFACE_MIN_SHARE * region_px)
    keep[0] = False
    return keep[labels]


def assess_transparency(target_mask: np.ndarray, depth: np.ndarray, threshold: float, *,
                        surface: np.ndarray | None = None) -> TransparencyResult:
    """IoU of the target's colour box and the box of its own depth; transparent when below ``threshold``.

    ``surface`` (H, W bool): the mask pixels whose depth lies above the table
    (``Segmentation.target_surface``): glass returns the table behind it, which is not
    the target's depth. Without it every reading counts. Either way only connected surfaces count
    (``connected_surface``), not glass's scattered mixed returns.
    """
    target_mask = np.asarray(target_mask, bool)
    if target_mask.shape != np.shape(depth):
        raise PerceptionError(f"target mask {target_mask.shape} and depth image {np.shape(depth)} differ in size")
    colour_box = mask_box(target_mask)
    if colour_box is None:
        raise PerceptionError("the target mask is empty: transparency needs the target in view")
    returns = np.asarray(depth) > 0 if surface is None else np.asarray(surface, bool)
    region_px = int(np.count_nonzero(target_mask))
    surfaces = connected_surface(target_mask & returns, region_px)
    depth_box = mask_box(surfaces)
    iou = box_iou(colour_box, depth_box)
    share = float(np.count_nonzero(surfaces)) / region_px
    return TransparencyResult(iou, iou < threshold and share < OPAQUE_SURFACE_SHARE, colour_box, depth_box,
                              threshold, share)
