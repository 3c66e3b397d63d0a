"""Target identification in a colour image behind one small interface.

A selector turns the top view's colour image (H, W, 3) uint8 RGB into a boolean
target mask (H, W). In simulation the camera's ground-truth mask is given
(``FixedMaskSelector`` over a callable); on the real cell an HSV colour range,
a region of interest, or a mask loaded from a file by the caller.
"""

from typing import Callable, Protocol

import numpy as np

from config.schema import TargetSelectorConfig
from core.errors import ConfigError, PerceptionError


class TargetSelector(Protocol):
    """``mask`` gives (H, W) bool, True on the target's pixels, or None when the selector knows the
    target is not in the scene at all. ``knows_presence``: an empty mask then means "hidden"."""

    knows_presence: bool

    def mask(self, colour: np.ndarray) -> np.ndarray | None: ...


class FixedMaskSelector:
    """A mask from elsewhere: ``source()`` gives it for the image just taken (sim truth, a mask file)."""

    def __init__(self, source: Callable[[], np.ndarray | None], *, knows_presence: bool = False):
        self.source, self.knows_presence = source, knows_presence

    def mask(self, colour: np.ndarray) -> np.ndarray | None:
        mask = self.source()
        if mask is None:
            return None
        mask = np.asarray(mask).astype(bool)
        if mask.shape != colour.shape[:2]:
            raise PerceptionError(f"target mask is {mask.shape} but the colour image is {colour.shape[:2]}; "
                                  "give a mask of the image's size")
        return mask


class HSVSelector:
    """Pixels whose OpenCV HSV (H 0-179, S, V 0-255) lies in [hsv_min, hsv_max]."""

    knows_presence = False

    def __init__(self, hsv_min, hsv_max):
        self.lo = np.asarray(hsv_min, np.uint8)
        self.hi = np.asarray(hsv_max, np.uint8)

    def mask(self, colour: np.ndarray) -> np.ndarray:
        import cv2

        hsv = cv2.cvtColor(np.ascontiguousarray(colour, np.uint8), cv2.COLOR_RGB2HSV)
        return cv2.inRange(hsv, self.lo, self.hi) > 0


class ROISelector:
    """Every pixel inside the box [u_min, v_min, u_max, v_max) (px)."""

    knows_presence = False

    def __init__(self, roi):
        self.roi = [int(v) for v in roi]

    def mask(self, colour: np.ndarray) -> np.ndarray:
        u0, v0, u1, v1 = self.roi
        h, w = colour.shape[:2]
        if u0 >= w or v0 >= h:
            raise PerceptionError(f"declutter.target_selector.roi={self.roi} lies outside the {w}x{h} image; "
                                  "give a box inside the image")
        mask = np.zeros((h, w), bool)
        mask[max(v0, 0):v1, max(u0, 0):u1] = True
        return mask


def make_target_selector(config: TargetSelectorConfig, mask_source: Callable[[], np.ndarray] | None = None
                         ) -> TargetSelector:
    """The selector the config names; ``sim_mask`` and ``mask_file`` need ``mask_source``
    (the sim's truth knows whether the target exists, so an empty mask there means hidden)."""
    if config.kind == "hsv":
        return HSVSelector(config.hsv_min, config.hsv_max)
    if config.kind == "roi":
        return ROISelector(config.roi)
    if mask_source is None:
        raise ConfigError(f"declutter.target_selector.kind={config.kind!r} needs a mask source "
                          "(the simulated camera's truth, or the mask file); none was given")
    return FixedMaskSelector(mask_source, knows_presence=config.kind == "sim_mask")
