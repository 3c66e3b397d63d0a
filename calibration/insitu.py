"""In situ visuo-tactile hand-eye calibration (phase 5; docs/calibration.md).

An immobilised object is seen by the camera from V viewpoints and touched by the UR5;
the tactile cloud, grounded in the UR5's kinematics (world frame), is the reference.
1. Each view's cloud, mapped into the world through the current extrinsic, is registered
   onto the tactile cloud with S-TIQF (the sparse taxels are the scene, the dense view the
   model): ``tactile ~= C_i @ visual``, so the view's own estimate is
   ``X_i = A_i^-1 @ C_i @ A_i @ X`` (``A_i`` = T_world_flange of the view).
2. The X_i are combined by a robust SE(3) mean (``se3.robust_se3_mean``); rejected views,
   views whose registration is flagged ambiguous and corrections beyond the configured
   maximum are outliers.
3. One joint Gauss-Newton over every inlier view's point-to-surface residuals
   (``refine.refine_jointly``) gives the answer; leaving each inlier view out in turn
   gives the jackknife spread reported as its uncertainty.
The same code calibrates a static camera (``A_i`` = identity, X = T_world_camera) and, with
``estimate_base``, the Panda's base in the world.
"""

import time
from dataclasses import dataclass, field

import numpy as np

from calibration.refine import ViewSurface, refine_jointly, refine_with_base, view_fit, view_surface
from calibration.se3 import jackknife_spread, pose_error, robust_se3_mean
from calibration.view_registration import register_view
from core.errors import PerceptionError
from core.transforms import apply, invert

MIN_VIEW_POINTS = 50  # fewer object points in a view: it did not see the object


@dataclass
class CalibrationView:
    """One viewpoint: the object's points in the camera frame (m) and the flange pose
    the Panda reported at capture (``T_base_flange``; the identity for a static camera)."""

    points_camera: np.ndarray
    T_base_flange: np.ndarray


@dataclass
class ViewReport:
    """One view's share of the answer: its registration, its own estimate and residuals."""

    index: int
    points: int
    matched_contacts: int = 0
    residual_rms_mm: float = float("nan")
    deviation_mm: float = float("nan")  # its own estimate against the combined one
    deviation_deg: float = float("nan")
    registration_cost_mm: float = float("nan")
    ambiguous: bool = False
    ambiguity_reason: str = ""
    outlier: bool = False
    reasons: list[str] = field(default_factory=list)


@dataclass
class InsituResult:
    """``T`` is the new extrinsic (T_flange_camera, or T_world_camera for a static camera)."""

    T: np.ndarray
    T_initial: np.ndarray
    views: list[ViewReport]
    loo_spread_mm: float
    loo_spread_deg: float
    contacts: int
    ok: bool
    problems: list[str]
    T_world_base: np.ndarray | None = None  # estimated when asked
    runtime_s: float = 0.0
    refine_iterations: int = 0
    per_view_estimates: list = field(default_factory=list)  # each view's own X_i

    @property
    def correction(self) -> tuple[float, float]:
        """(mm, deg) the calibration moved the extrinsic."""
        t, r = pose_error(self.T, self.T_initial)
        return t * 1000, r

    @property
    def outliers(self) -> list[int]:
        return [v.index for v in self.views if v.outlier]


def calibrate_eye_in_hand(views: list[CalibrationView], tactile_world: np.ndarray, T_world_base: np.ndarray,
                          T_flange_camera: np.ndarray, cfg, *, seed: int = 0) -> InsituResult:
    """The Panda's camera extrinsic from V views and the tactile cloud (world, m)."""
    A = [T_world_base @ v.T_base_flange for v in views]
    return _calibrate([v.points_camera for v in views], A, tactile_world, T_flange_camera, cfg, seed)


def calibrate_eye_to_hand(clouds_camera: list[np.ndarray], tactile_world: np.ndarray, T_world_camera: np.ndarray,
                          cfg, *, seed: int = 0) -> InsituResult:
    """A static camera's pose in the world from its captures of the object and the tactile cloud."""
    return _calibrate(list(clouds_camera), [np.eye(4)] * len(clouds_camera), tactile_world, T_world_camera, cfg, seed)


def calibrate_with_base(views: list[CalibrationView], tactile_world: np.ndarray, T_world_base0: np.ndarray,
                        T_flange_camera0: np.ndarray, cfg, *, seed: int = 0) -> InsituResult:
    """Eye-in-hand when the Panda's base in the world is known only roughly (``T_world_base0``).

    The eye-in-hand calibration from the rough base first (its per-view registrations absorb
    the base's error too), then one joint fit of the camera and the base over every inlier
    view's point-to-surface residuals, through the same gate schedule.
    """
    first = calibrate_eye_in_hand(views, tactile_world, T_world_base0, T_flange_camera0, cfg, seed=seed)
    inliers = [i for i, v in enumerate(first.views) if not v.outlier]
    if len(inliers) < 3:
        first.problems.append("the base needs at least 3 inlier views with distinct orientations")
        first.ok = False
        return first
    surfaces = [view_surface(views[i].points_camera, views[i].T_base_flange, cfg.refine_normal_k) for i in inliers]
    X, B = first.T, T_world_base0
    for gate in [*cfg.refine_gate_schedule_m, cfg.refine_gate_m]:
        X, B = refine_with_base(surfaces, X, B, tactile_world, gate_m=gate, iterations=cfg.refine_iterations)
    result = calibrate_eye_in_hand(views, tactile_world, B, X, cfg, seed=seed)
    result.T_initial, result.T_world_base = T_flange_camera0, B
    return result


def _calibrate(clouds, A, tactile, X0, cfg, seed) -> InsituResult:
    start = time.perf_counter()
    tactile = np.asarray(tactile, float).reshape(-1, 3)
    problems = _input_problems(clouds, tactile, cfg)
    reports = [ViewReport(i, len(c)) for i, c in enumerate(clouds)]
    if problems:
        return InsituResult(X0, X0, reports, np.inf, np.inf, len(tactile), False, problems)
    rng = np.random.default_rng(seed)
    per_view = [_register_view(c, Ai, X0, tactile, cfg, rep, rng) for c, Ai, rep in zip(clouds, A, reports)]
    seen = [i for i, c in enumerate(clouds) if len(c) >= MIN_VIEW_POINTS]
    registered = [i for i in seen if not reports[i].outlier]
    if len(seen) < cfg.min_views:
        problems.append(f"only {len(seen)} of {len(clouds)} views see the object (need {cfg.min_views}); "
                        "aim the views at the object")
        return _finish(X0, X0, reports, per_view, tactile, [], cfg, problems, start)
    for i in seen:  # a failed registration does not make the view's data bad: the joint fit judges it
        reports[i].outlier = False
    starts = [X0]
    if registered:
        mean = robust_se3_mean([per_view[i] for i in registered], k=cfg.outlier_k, floor_m=cfg.outlier_floor_m,
                               floor_deg=cfg.outlier_floor_deg)
        for i, ok in zip(registered, mean.inlier):
            if not ok:
                reports[i].reasons.append(f"its own estimate is beyond {mean.threshold_m * 1000:.0f} mm / "
                                          f"{mean.threshold_deg:.1f} deg of the others' (robust mean)")
        starts = [mean.T, X0] + [per_view[i] for i, ok in zip(registered, mean.inlier) if ok]
    surfaces = {i: view_surface(clouds[i], A[i], cfg.refine_normal_k) for i in seen}
    X, iters = best_joint_fit(list(surfaces.values()), starts, tactile, cfg)
    inliers = _residual_inliers(surfaces, X, tactile, cfg, reports)
    if 0 < len(inliers) < len(seen):
        X, iters = best_joint_fit([surfaces[i] for i in inliers], [X], tactile, cfg)
    result = _finish(X, X0, reports, per_view, tactile, inliers, cfg, problems, start, surfaces)
    result.refine_iterations = iters
    return result


def best_joint_fit(surfaces, starts, tactile, cfg) -> tuple[np.ndarray, int]:
    """The joint fit from each start through the gate schedule; the lowest truncated cost wins."""
    best, best_cost, total = None, np.inf, 0
    for X in starts:
        for gate in [*cfg.refine_gate_schedule_m, cfg.refine_gate_m]:
            X, it = refine_jointly(surfaces, X, tactile, gate_m=gate, iterations=cfg.refine_iterations)
            total += it
        cost = truncated_cost(surfaces, X, tactile, cfg.refine_gate_m)
        if cost < best_cost:
            best, best_cost = X, cost
    return best, total


def truncated_cost(surfaces, X, tactile, gate_m: float) -> float:
    """Sum over views of min(r^2, gate^2) per taxel point, gate^2 for those not on the view's surface."""
    cost = 0.0
    for s in surfaces:
        fit = view_fit(s, X, tactile, gate_m)
        cost += float(np.sum(np.minimum(fit.residuals ** 2, gate_m ** 2))) + (len(tactile) - fit.matched) * gate_m ** 2
    return cost


def _residual_inliers(surfaces, X, tactile, cfg, reports) -> list[int]:
    """Views whose residual at the joint fit is in line with the others', and on whose surface as many
    tactile points lie; the rest are flagged. A view far off keeps a small residual on the few
    points its gate still takes (a flange 2 cm / 3 deg off: 17-30 matched, the others 87-141)."""
    fits = {i: view_fit(s, X, tactile, cfg.refine_gate_m) for i, s in surfaces.items()}
    valid = [f.rms_m for f in fits.values() if np.isfinite(f.rms_m)]
    limit = max(cfg.residual_floor_m, cfg.residual_k * float(np.median(valid))) if valid else 0.0
    fewest = cfg.outlier_match_share * float(np.median([f.matched for f in fits.values()]))
    inliers = []
    for i, f in fits.items():
        r = f.rms_m
        if np.isfinite(r) and r <= limit and f.matched >= fewest:
            inliers.append(i)
            continue
        reports[i].outlier = True
        if not (np.isfinite(r) and r <= limit):
            reports[i].reasons.append(f"its residual at the joint fit, {r * 1000:.2f} mm RMS, exceeds {limit * 1000:.2f} mm "
                                      "(the object moved, or the flange pose of this view is wrong)")
        else:
            reports[i].reasons.append(f"only {f.matched} tactile points lie on its surface at the joint fit, under "
                                      f"{cfg.outlier_match_share:.0%} of the views' median (the object moved, or the "
                                      "flange pose of this view is wrong)")
    return inliers


def _input_problems(clouds, tactile, cfg) -> list[str]:
    problems = []
    if len(clouds) < cfg.min_views:
        problems.append(f"{len(clouds)} views given, the calibration needs at least {cfg.min_views} "
                        f"(calibration.min_views); capture more views (--views)")
    if len(tactile) < cfg.min_contacts:
        problems.append(f"{len(tactile)} tactile contact points, the calibration needs at least {cfg.min_contacts} "
                        "(calibration.min_contacts); touch the object more (--touches) or touch where it is closer")
    return problems


def _register_view(points_camera, A, X0, tactile, cfg, report: ViewReport, rng) -> np.ndarray:
    """S-TIQF of one view onto the tactile cloud; the view's own estimate of X."""
    if len(points_camera) < MIN_VIEW_POINTS:
        report.outlier = True
        report.reasons.append(f"only {len(points_camera)} points of the object in view; aim the view at it")
        return X0
    pick = rng.choice(len(points_camera), size=min(cfg.view_points, len(points_camera)), replace=False)
    model = apply(A @ X0, points_camera[pick])
    reach = float(np.linalg.norm(model.mean(axis=0) - (A @ X0)[:3, 3]))  # camera to object (m)
    try:
        reg = register_view(model, tactile, max_shift_m=cfg.max_correction_m + reach * np.radians(cfg.max_correction_deg))
    except PerceptionError as exc:
        report.outlier = True
        report.reasons.append(f"registration failed: {exc}")
        return X0
    X = invert(A) @ reg.T @ A @ X0
    report.registration_cost_mm = reg.cost * 1000
    report.ambiguous, report.ambiguity_reason = reg.ambiguous, reg.ambiguity_reason
    moved_m, moved_deg = pose_error(X, X0)
    if moved_m > cfg.max_correction_m or moved_deg > cfg.max_correction_deg:
        report.outlier = True
        report.reasons.append(f"the registration moved the camera {moved_m * 1000:.0f} mm / {moved_deg:.1f} deg, "
                              f"beyond calibration.max_correction ({cfg.max_correction_m * 1000:.0f} mm / "
                              f"{cfg.max_correction_deg:.0f} deg): it did not converge on this object")
        report.reasons.append("(its registration failed; the view still takes part in the joint fit)")
    elif not reg.converged:
        report.reasons.append("its registration stopped at the iteration limit before converging")
    return X


def _finish(X, X0, reports, per_view, tactile, inliers, cfg, problems, start, surfaces=None) -> InsituResult:
    for rep, Xi in zip(reports, per_view):
        rep.deviation_mm, rep.deviation_deg = (v * s for v, s in zip(pose_error(Xi, X), (1000, 1)))
    loo_m = loo_deg = float("inf")
    if surfaces is not None:
        for i, s in surfaces.items():
            fit = view_fit(s, X, tactile, cfg.refine_gate_m)
            reports[i].matched_contacts, reports[i].residual_rms_mm = fit.matched, fit.rms_m * 1000
        loo_m, loo_deg = _leave_one_out(X, [surfaces[i] for i in inliers], tactile, cfg)
        problems.extend(_quality_problems(loo_m, loo_deg, inliers, reports, cfg))
    return InsituResult(X, X0, reports, loo_m * 1000, loo_deg, len(tactile), not problems, problems,
                        runtime_s=time.perf_counter() - start, per_view_estimates=per_view)


def _leave_one_out(X, surfaces: list[ViewSurface], tactile, cfg) -> tuple[float, float]:
    if len(surfaces) < 3:
        return float("inf"), float("inf")
    loo = [refine_jointly(surfaces[:j] + surfaces[j + 1:], X, tactile, gate_m=cfg.refine_gate_m,
                          iterations=cfg.refine_iterations)[0] for j in range(len(surfaces))]
    return jackknife_spread(X, loo)


def _quality_problems(loo_m, loo_deg, inliers, reports, cfg) -> list[str]:
    problems = []
    if len(inliers) < cfg.min_views:
        problems.append(f"only {len(inliers)} inlier views (need {cfg.min_views}): the views disagree. "
                        "Did the object move between views? Immobilise it and rerun")
    elif loo_m > cfg.accept_loo_m or loo_deg > cfg.accept_loo_deg:
        problems.append(f"leave-one-out spread {loo_m * 1000:.2f} mm / {loo_deg:.3f} deg exceeds the acceptance "
                        f"({cfg.accept_loo_m * 1000:.1f} mm / {cfg.accept_loo_deg:.2f} deg): the views disagree "
                        "(object moved? too few touches on the parts the camera sees?); the current calibration is kept")
    if len(inliers) < len(reports) and len(inliers) >= cfg.min_views:
        n = len(reports) - len(inliers)
        if n > len(reports) // 2:
            problems.append(f"{n} of {len(reports)} views are outliers: the object may have moved; immobilise it")
    return problems
