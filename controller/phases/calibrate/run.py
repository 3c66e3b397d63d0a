"""``run_calibration``: phase 5 on the cell's devices, wired to ``calibration.insitu`` and ``calibration.grid``.

In situ (``method`` "insitu"): the survey view finds the immobilised object, ``views - 1`` more
views see it from spread poses, ``touches`` guarded UR5 touches feel it, and the visual clouds
are registered onto the tactile cloud to correct ``T_flange_camera``. Grid ("grid"): the same
number of views of the ChArUco board, ``cv2.calibrateHandEye``. "both" runs the two on the same
cell, the in situ answer first (it is the one a technician writes). Frames as DESIGN.md; the
extrinsic the result starts from is the configured (nominal) one.
"""

import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from calibration.grid import GridResult, calibrate_grid
from calibration.insitu import CalibrationView, InsituResult, calibrate_eye_in_hand
from calibration.plan import top_cover
from calibration.table_plane import table_extrinsic
from controller.phases.calibrate.board_views import board_view, plan_board_views
from controller.phases.calibrate.touches import seen_top, touch_object
from controller.phases.calibrate.views import MIN_OBJECT_POINTS, capture, find_object, object_view, plan_views, survey
from controller.phases.explore_actions import prepare_touching
from core.errors import ConfigError, LimitViolation, SafetyStop

METHODS = ("insitu", "grid", "both")
TOUCH_REGION_MARGIN_M = 0.02  # the object's region through the table-plane extrinsic, grown by this


@dataclass
class CalibrationResult:
    """What a calibration gave; ``T`` is the extrinsic it would write (in situ's, or the grid's alone)."""

    method: str
    T_flange_camera_before: np.ndarray
    T_world_base: np.ndarray
    views: list[CalibrationView] = field(default_factory=list)
    tactile: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    insitu: InsituResult | None = None
    grid: GridResult | None = None
    problems: list[str] = field(default_factory=list)
    robot_time_s: float = 0.0
    wall_s: float = 0.0
    insitu_robot_time_s: float = 0.0
    grid_robot_time_s: float = 0.0
    touches: dict = field(default_factory=dict)  # tried, contacted, refused
    X_table: np.ndarray | None = None  # the table-plane extrinsic the in situ fit started from

    @property
    def answer(self) -> InsituResult | GridResult | None:
        return self.insitu if self.method in ("insitu", "both") else self.grid

    @property
    def ok(self) -> bool:
        return self.answer is not None and self.answer.ok and not self.problems

    @property
    def T(self) -> np.ndarray:
        return self.answer.T if self.ok else self.T_flange_camera_before


def run_calibration(dev, *, method: str = "insitu", views: int | None = None, touches: int | None = None,
                    seed: int = 0, colour=None, action: Callable | None = None, progress: Callable | None = None,
                    before_touching: Callable | None = None) -> CalibrationResult:
    """Calibrate the camera on ``dev`` (``explore_actions.ExplorationDevices``: arms behind SafeArm).

    ``colour``: the colour stream for the grid (``capture()``, ``K()``); ``action(kind, **fields)`` is
    called before every robot action (the supervisor records it and may interrupt);
    ``progress(stage, done, total, note)`` reports as it goes; ``before_touching()`` runs once before
    the first touch (the operator confirms the object is immobilised).
    """
    if method not in METHODS:
        raise ConfigError(f"calibration method {method!r}: choose one of {', '.join(METHODS)}")
    cfg = dev.config.calibration
    n_views, n_touches = views or cfg.views, touches if touches is not None else cfg.touches
    out = CalibrationResult(method, dev.T_flange_camera.copy(), dev.T_world_panda_base.copy())
    start_wall, rng = time.perf_counter(), np.random.default_rng(seed)
    if method in ("insitu", "both"):
        t0 = _robot_ns(dev)
        _insitu(dev, cfg, out, n_views, n_touches, rng, seed, action, progress, before_touching)
        out.insitu_robot_time_s = (_robot_ns(dev) - t0) / 1e9
    if method in ("grid", "both"):
        if colour is None:
            out.problems.append("the grid baseline needs the camera's colour stream at its own resolution; "
                                "it is assembled only in the simulated cell (use --sim or --method insitu)")
        else:
            t0 = _robot_ns(dev)
            out.grid = _grid(dev, cfg, colour, n_views, rng, action, progress)
            out.grid_robot_time_s = (_robot_ns(dev) - t0) / 1e9
    out.robot_time_s = out.insitu_robot_time_s + out.grid_robot_time_s
    out.wall_s = time.perf_counter() - start_wall
    return out


def _insitu(dev, cfg, out: CalibrationResult, n_views, n_touches, rng, seed, action, progress, before_touching):
    _act(action, "view", purpose="survey")
    full = [survey(dev, cfg, rng)]
    _report(progress, "view", 1, n_views, "survey")
    coarse = find_object(dev, cfg, full[0], dev.T_flange_camera, cfg.region_margin_m, rng)
    for v in plan_views(dev, cfg, coarse, full[0], rng):
        if len(full) >= n_views:
            break
        _act(action, "view", index=len(full))
        try:
            full.append(capture(dev, v.q))
        except LimitViolation:
            continue  # SafeArm refused the way there before the arm moved: the next candidate
        _report(progress, "view", len(full), n_views, f"{len(full[-1].points_camera)} points")
    if len(full) < n_views:
        out.problems.append(f"only {len(full)} of {n_views} views were reachable; put the object nearer "
                            "the middle of the table")
    # The table seen from every view gives an extrinsic good to millimetres: the object's region
    # through it is where the UR5 will find the object (through the configured one it can be cm off).
    A = [dev.T_world_panda_base @ v.T_base_flange for v in full]
    X_table = table_extrinsic([v.points_camera for v in full], A, dev.T_flange_camera, rng) if len(full) >= 3 \
        else dev.T_flange_camera
    out.X_table = X_table
    found = find_object(dev, cfg, full[0], X_table, TOUCH_REGION_MARGIN_M, rng)
    out.views = [object_view(dev, cfg, v, X_table, found, rng) for v in full]
    _report(progress, "view", len(full), n_views, "object points per view: " + ", ".join(str(len(v.points_camera)) for v in out.views))
    if len(found.object_world) < MIN_OBJECT_POINTS:
        out.problems.append(f"the survey view sees {len(found.object_world)} points of an object near "
                            f"calibration.object_hint_xyz={list(cfg.object_hint_xyz)}: none there, or it is "
                            "transparent (no depth); put an opaque object there or set the hint")
        return
    cover = top_cover(seen_top(found)[1])
    if cover < cfg.min_top_cover:
        out.problems.append(f"the survey's returns cover {cover:.0%} of the object's top (under calibration."
                            f"min_top_cover={cfg.min_top_cover:.0%}): it is transparent or shiny, and neither its "
                            "views nor the touches planned on them can be trusted; use an opaque object, or "
                            "--method grid")
        return
    if before_touching is not None:
        before_touching()
    opening = prepare_touching(dev)
    try:
        touching = touch_object(dev, cfg, found, n_touches, opening, action=action, progress=progress)
    except SafetyStop as exc:
        if dev.ur5.safety_state().can_move:
            raise
        out.problems.append(f"the UR5 stopped during a touch ({exc}); a part of the finger without taxels met the "
                            "clamped object. Recover the arm; the current calibration is kept")
        return
    out.tactile = touching.cloud
    out.touches = {"tried": touching.tried, "contacted": touching.contacted, "refused": touching.refused}
    _report(progress, "fit", 0, 1, f"{len(out.tactile)} tactile points, {len(out.views)} views")
    out.insitu = calibrate_eye_in_hand(out.views, out.tactile, dev.T_world_panda_base, X_table, cfg, seed=seed)
    out.insitu.T_initial = dev.T_flange_camera.copy()  # the change is against the configured extrinsic
    _report(progress, "fit", 1, 1, "accepted" if out.insitu.ok else "; ".join(out.insitu.problems))


def _grid(dev, cfg, colour, n_views, rng, action, progress) -> GridResult:
    flanges, detections = [], []
    for v in plan_board_views(dev, cfg.board, rng):
        if len(flanges) >= n_views:
            break
        _act(action, "view", purpose="board", index=len(flanges))
        try:
            T_bf, found = board_view(dev, colour, cfg.board, v.q)
        except LimitViolation:
            continue  # SafeArm refused the way there: the next candidate
        flanges.append(T_bf)
        detections.append(found)
        _report(progress, "board", len(flanges), n_views, "detected" if found else "board not detected")
    result = calibrate_grid(flanges, detections, dev.T_flange_camera, min_views=cfg.min_views)
    if len(flanges) < n_views:
        result.problems.append(f"only {len(flanges)} of {n_views} board views are reachable and see the whole board; "
                               "move the board (calibration.board.centre_xy) nearer the Panda")
    return result


def _robot_ns(dev) -> int:
    """The arms' own clock (the simulated clock in sim, monotonic on the real cell)."""
    return int(dev.ur5.joint_state().t_ns)


def _act(action, kind, **fields):
    if action is not None:
        action(kind, **fields)


def _report(progress, stage, done, total, note):
    if progress is not None:
        progress(stage, done, total, note)
