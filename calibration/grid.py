"""The grid baseline: a ChArUco board on the table, OpenCV detection and ``solvePnP`` per
view, then ``cv2.calibrateHandEye`` (TSAI; PARK, HORAUD, ANDREFF, DANIILIDIS to compare).

Frames: the board frame is OpenCV's (origin at the board image's top-left corner, x along
its columns, y along its rows, z into the board); ``T_camera_board`` per view from PnP;
the flange poses as the Panda reported them; the answer is ``T_flange_camera``.
"""

from dataclasses import dataclass, field

import numpy as np

from calibration.se3 import pose_error
from core.transforms import make_T

HAND_EYE_METHODS = ("TSAI", "PARK", "HORAUD", "ANDREFF", "DANIILIDIS")


def _cv2():
    import cv2  # imported on use: the in situ path never needs it
    return cv2


def charuco_board(spec):
    """The OpenCV board of a ``config.calibration.CharucoBoardConfig``."""
    cv2 = _cv2()
    dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, spec.dictionary))
    return cv2.aruco.CharucoBoard((spec.squares_x, spec.squares_y), spec.square_m, spec.marker_m, dictionary)


def board_image(spec, px_per_m: float = 8000.0) -> np.ndarray:
    """The printed board (uint8 grey), ``px_per_m`` resolution, no margin: it maps onto a plate of the board's size."""
    size = (int(round(spec.squares_x * spec.square_m * px_per_m)), int(round(spec.squares_y * spec.square_m * px_per_m)))
    return charuco_board(spec).generateImage(size, marginSize=0, borderBits=1)


@dataclass
class BoardPose:
    T_camera_board: np.ndarray
    corners: int
    reprojection_px: float


def detect_board(colour: np.ndarray, K: np.ndarray, spec, dist: np.ndarray | None = None) -> BoardPose | None:
    """The board's pose in one colour image; None when fewer than ``spec.min_corners`` corners are found."""
    cv2 = _cv2()
    board = charuco_board(spec)
    grey = cv2.cvtColor(colour, cv2.COLOR_RGB2GRAY) if colour.ndim == 3 else colour
    corners, ids, _, _ = cv2.aruco.CharucoDetector(board).detectBoard(grey)
    if ids is None or len(ids) < spec.min_corners:
        return None
    obj = board.getChessboardCorners()[ids.ravel()]
    dist = np.zeros(5) if dist is None else dist
    ok, rvec, tvec = cv2.solvePnP(obj, corners, K, dist, flags=cv2.SOLVEPNP_ITERATIVE)
    if not ok:
        return None
    proj, _ = cv2.projectPoints(obj, rvec, tvec, K, dist)
    err = float(np.sqrt(np.mean(np.sum((proj.reshape(-1, 2) - corners.reshape(-1, 2)) ** 2, axis=1))))
    return BoardPose(make_T(cv2.Rodrigues(rvec)[0], tvec.ravel()), len(ids), err)


@dataclass
class GridResult:
    """``T`` = T_flange_camera by ``method`` (TSAI by default); ``alternatives`` by every other method."""

    T: np.ndarray
    method: str
    views_used: int
    views_detected: list[bool]
    reprojection_px: list[float]
    alternatives: dict = field(default_factory=dict)
    ok: bool = True
    problems: list[str] = field(default_factory=list)
    info: dict = field(default_factory=dict)


def hand_eye(T_base_flange: list[np.ndarray], T_camera_board: list[np.ndarray], method: str = "TSAI") -> np.ndarray:
    """``cv2.calibrateHandEye`` for an eye-in-hand camera: T_flange_camera."""
    cv2 = _cv2()
    R, t = cv2.calibrateHandEye([T[:3, :3] for T in T_base_flange], [T[:3, 3].reshape(3, 1) for T in T_base_flange],
                                [T[:3, :3] for T in T_camera_board], [T[:3, 3].reshape(3, 1) for T in T_camera_board],
                                method=getattr(cv2, f"CALIB_HAND_EYE_{method}"))
    return make_T(R, np.asarray(t).ravel())


def calibrate_grid(T_base_flange: list[np.ndarray], detections: list[BoardPose | None], T_previous: np.ndarray,
                   *, min_views: int = 3) -> GridResult:
    """Hand-eye from the views where the board was detected; the previous extrinsic when too few were."""
    used = [(F, d) for F, d in zip(T_base_flange, detections) if d is not None]
    detected = [d is not None for d in detections]
    errors = [d.reprojection_px if d is not None else float("nan") for d in detections]
    if len(used) < max(3, min_views):
        return GridResult(T_previous, "TSAI", len(used), detected, errors, ok=False,
                          problems=[f"the board was detected in {len(used)} of {len(detections)} views (need "
                                    f"{max(3, min_views)}): check that it lies flat, is lit and is in view"])
    F, B = [u[0] for u in used], [u[1].T_camera_board for u in used]
    answers = {m: hand_eye(F, B, m) for m in HAND_EYE_METHODS}
    result = GridResult(answers["TSAI"], "TSAI", len(used), detected, errors, alternatives=answers)
    consistency = [_board_in_base(Fi, answers["TSAI"], Bi) for Fi, Bi in zip(F, B)]
    spread = max(pose_error(a, consistency[0])[0] for a in consistency)
    result.info = {"board_in_base_spread_mm": spread * 1000}
    return result


def _board_in_base(T_base_flange, X, T_camera_board) -> np.ndarray:
    """Where the board lies in the Panda's base by one view: the same for every view when X is right."""
    return T_base_flange @ X @ T_camera_board
