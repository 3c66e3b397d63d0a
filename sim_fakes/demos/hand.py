"""A simple human hand for scripted demonstrations: a clamp of palm, fingers, thumb and forearm.

Hand frame (m): origin at the grasp centre, +z the approach direction (from the palm
towards the grasped part), the fingers on the +y side of the part and the thumb on the
-y side, +x across the fingers (index towards +x). ``gap`` is the half-width of the
grasped part along y. The forearm leaves the palm along -z. ``KEYPOINTS`` are the 21
OpenPose hand keypoints (wrist, then thumb, index, middle, ring and little finger, base to
tip) in the hand frame.
"""

import numpy as np

from core.transforms import make_T
from sim_fakes.world.mesh_builders import box, lathe, transformed
from sim_fakes.world.shapes import ShapeInstance

FINGER_W = 0.016   # m, thickness of the finger and thumb slabs
PALM_T = 0.022
FOREARM_R = 0.028
FOREARM_L = 0.22


def make_hand(gap: float, depth: float | None = None) -> tuple[ShapeInstance, np.ndarray]:
    """(the hand's shape, its (21,3) keypoints), for a part of half-width ``gap`` (m).

    The fingers end ``depth`` (m) past the grasp centre along +z (default: gap + 18 mm,
    around the far side of a thin part).
    """
    back = -gap - 0.012      # palm's front face
    reach = (gap + 0.018 if depth is None else depth) - back  # finger length along z
    palm = box((0.08, 2 * gap + 2 * FINGER_W + 0.004, PALM_T), center=(0, 0, back - PALM_T / 2), name="palm")
    fingers = box((0.075, FINGER_W, reach), center=(0, gap + 0.001 + FINGER_W / 2, back + reach / 2), name="fingers")
    thumb = box((0.03, FINGER_W, reach), center=(0.02, -gap - 0.001 - FINGER_W / 2, back + reach / 2), name="thumb")
    arm = lathe([(0, 0), (FOREARM_R, 0), (FOREARM_R, FOREARM_L), (0, FOREARM_L)], "forearm", segments=20)
    flip = np.diag([1.0, -1.0, -1.0])  # arm along -z from the palm's back
    arm = transformed(arm, make_T(flip, [0, 0, back - PALM_T + 0.004]))
    shape = ShapeInstance("box", {"gap": gap}, np.ones(3), (palm, fingers, thumb, arm))
    return shape, _keypoints(gap, back, reach)


def _keypoints(gap: float, back: float, reach: float) -> np.ndarray:
    wrist = [0.0, 0.0, back - PALM_T - 0.01]
    thumb = [[0.02, -gap - FINGER_W / 2, back - PALM_T + k * (reach + PALM_T) / 3] for k in range(4)]
    fingers = [[x, gap + FINGER_W / 2, back - PALM_T + k * (reach + PALM_T) / 3]
               for x in (0.028, 0.01, -0.01, -0.028) for k in range(4)]
    return np.array([wrist, *thumb, *fingers], float)
