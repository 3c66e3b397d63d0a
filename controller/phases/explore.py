"""Phase 2, explore: shared active perception of the target with the camera and the taxels.

Wiring only. The phase builds one occupancy grid over the target's region, the
reachable view and touch candidates, then repeats: score every candidate of both
sensors on the grid (``perception.information_gain``), let the strategy choose
(``perception.active``), execute the action (``explore_actions``), update the grid.
Inputs the later issues provide are taken as plain values: the target's region
and the other objects' points (from the declutter phase's segmentation), a
``segment(frame) -> (H, W) bool`` mask of the target in a camera frame, and the
transparency heuristic's flag.
"""

import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from controller.phases.explore_actions import (KNOWN_FREE_P, ExplorationDevices, TouchRefused, ViewRefused,
                                               execute_touch, execute_view, prepare_touching)
from controller.phases.explore_pose import discriminate_pose
from core.errors import PerceptionError
from perception.active import Budget, Costs, Selector
from perception.information_gain import GainScorer, sweep_bundle, view_bundle
from perception.occupancy import OccupancyGrid
from perception.target_region import TargetRegion
from perception.visuotactile_cloud import VisuoTactileCloud
from planning.touches import bare_first, pad_specs, touch_candidates
from planning.views import view_candidates

BLOCKED_NEAR_M = 0.02
MIN_SEEN_HEIGHT_M = 0.005  # a target box flatter than this was not seen in depth


@dataclass
class ExplorationTarget:
    """What the phase knows of the target before it starts (world frame, m).

    ``region_lo``/``region_hi``: the grid's box (the target's box and a margin);
    ``box_lo``/``box_hi``: the target segment's own box, the prior of its surface region
    (None: the region less ``exploration.region_margin_m``, down to the region's floor).
    """

    region_lo: np.ndarray
    region_hi: np.ndarray
    transparent: bool
    segment: Callable  # RGBDFrame -> (H, W) bool mask of the target
    obstacle_points: np.ndarray  # (N,3) points of every other object, for touch collision checks
    box_lo: np.ndarray | None = None
    box_hi: np.ndarray | None = None
    category: str | None = None  # the job's category: active_pose reconstructs and registers it
    axis_xy: np.ndarray | None = None  # the vertical axis side touches aim at (None: the region's centre)

    def target_box(self, margin_m: float) -> tuple[np.ndarray, np.ndarray]:
        if self.box_lo is not None and self.box_hi is not None:
            return np.asarray(self.box_lo, float), np.asarray(self.box_hi, float)
        lo, hi = np.asarray(self.region_lo, float) + margin_m, np.asarray(self.region_hi, float) - margin_m
        lo[2] = self.region_lo[2]
        return lo, np.maximum(hi, lo + 1e-3)


@dataclass
class Step:
    """One executed action."""

    kind: str
    index: int
    expected_gain_bits: float
    net_bits: float
    decision_s: float  # scoring every candidate and choosing
    entropy_after_bits: float
    new_points: int
    contacted: bool | None = None
    purpose: str = "explore"  # or "pose": an active_pose touch after the budget, to tell hypotheses apart
    blocked: bool = False  # a touch the arm's force guard ended before any taxel felt it


@dataclass
class ExplorationResult:
    cloud: VisuoTactileCloud
    grid: OccupancyGrid
    region: TargetRegion
    steps: list[Step]
    views: list
    touches: list
    candidates_s: float  # building the candidate sets and tracing their beams once (IK, collision)
    stopped: str  # "budget" or "low_gain"
    entropy_start_bits: float = 0.0
    decision_times_s: list[float] = field(default_factory=list)
    refused_touches: int = 0  # candidates SafeArm refused the way to; not counted in the budget
    refused_views: int = 0  # the same for views
    pose: list = field(default_factory=list)  # active_pose: one PoseCheck per estimate (explore_pose)
    pose_stopped: str = ""  # active_pose: "not_ambiguous", "budget", "no_separating_touch"
    blocked_starts: list = field(default_factory=list)  # world start points (m) of touches the force guard ended


def budget_for(config, transparent: bool) -> Budget:
    """The seed's budgets: 3 views + 5 touches for opaque targets, 20 touches for transparent ones."""
    ex = config.exploration
    if transparent:
        return Budget(ex.budget_views_transparent, ex.budget_touches_transparent)
    return Budget(ex.budget_views, ex.budget_touches)


def run_exploration(dev: ExplorationDevices, target: ExplorationTarget, *, strategy: str = "active",
                    budget: Budget | None = None, rng: np.random.Generator | None = None,
                    on_step: Callable | None = None) -> ExplorationResult:
    """Explore the target until the budget is spent or the best expected net gain is too low.

    ``active_pose`` then touches where the pose hypotheses disagree most (``explore_pose``)."""
    cfg, ex = dev.config, dev.config.exploration
    rng = np.random.default_rng(0) if rng is None else rng
    budget = budget_for(cfg, target.transparent) if budget is None else budget
    if strategy == "active_pose" and not target.category:
        raise PerceptionError("strategy='active_pose' needs the target's category (ExplorationTarget.category) "
                              "to reconstruct and register it; give the job's category")
    grid, region = _grid_and_region(cfg, target)
    t0 = time.perf_counter()
    opening = prepare_touching(dev)
    views, touches = _candidates(dev, target, grid, opening, rng)
    scorer = GainScorer(grid, _bundles(dev, grid, views, touches))
    result = ExplorationResult(VisuoTactileCloud(), grid, region, [], views, touches, time.perf_counter() - t0,
                               "budget", grid.total_entropy())
    selector = Selector(strategy, budget, Costs(ex.view_cost, ex.touch_cost, ex.transparent_view_weight,
                                                ex.min_net_gain), target.transparent, rng)
    act = _Actions(dev, target, result, opening, on_step)
    while True:
        t_decide = time.perf_counter()
        view_gains, touch_gains = touch_and_view_gains(scorer, result, ex.target_weighting)
        choice = selector.choose(view_gains, touch_gains)
        decision_s = time.perf_counter() - t_decide
        result.decision_times_s.append(decision_s)
        if choice is None:
            spent = all(selector.used[k] >= selector.budget.of(k) for k in ("view", "touch"))
            result.stopped = "budget" if spent else "low_gain"
            break
        if not act.run(choice, decision_s):
            selector.refund(choice)
    if strategy == "active_pose":
        discriminate_pose(act, selector, lambda: touch_and_view_gains(scorer, result, ex.target_weighting)[1])
    return result


def touch_and_view_gains(scorer: GainScorer, result: ExplorationResult, weighted: bool):
    """(view gains, touch gains) in bits now; a touch whose bare finger end would meet known
    surface before its pad scores 0 (it would push the target, not feel it), and so does one
    starting within BLOCKED_NEAR_M (horizontally) of a touch the force guard ended: what stopped
    that one stands in the way there."""
    weights = result.region.gain_weights(KNOWN_FREE_P) if weighted else None
    gains = scorer.gains(weights)
    n_views = len(result.views)
    touch_gains = gains[n_views:]
    p_flat = result.grid.probability().reshape(-1)
    touch_gains[[bare_first(result.grid, t, p_flat=p_flat) for t in result.touches]] = 0.0
    touch_gains[near_blocked(result.touches, result.blocked_starts)] = 0.0
    return gains[:n_views], touch_gains


def near_blocked(touches, blocked_starts) -> np.ndarray:
    """(N,) bool: the touches whose start lies within BLOCKED_NEAR_M of a blocked touch's start, horizontally."""
    if not blocked_starts or not touches:
        return np.zeros(len(touches), bool)
    starts = np.array([t.T_world_gripper_start[:2, 3] for t in touches])
    blocked = np.array(blocked_starts)[:, :2]
    return np.linalg.norm(starts[:, None, :] - blocked[None, :, :], axis=2).min(axis=1) < BLOCKED_NEAR_M


@dataclass
class _Actions:
    """Executes chosen actions and records them as steps of ``result``."""

    dev: ExplorationDevices
    target: ExplorationTarget
    result: ExplorationResult
    opening: float
    on_step: Callable | None

    def run(self, choice, decision_s: float, purpose: str = "explore") -> bool:
        """Execute ``choice``; False when SafeArm refused the way to it (nothing was done)."""
        result, grid, step = self.result, self.result.grid, len(self.result.steps)
        if choice.kind == "view":
            try:
                points = execute_view(self.dev, result.views[choice.index], grid, self.target.segment, result.region)
            except ViewRefused:  # the joint path there leaves the envelope: try another
                result.refused_views += 1
                return False
            result.cloud.add(points, "camera", step)
            contacted, blocked, new = None, False, len(points)
        else:
            try:
                outcome = execute_touch(self.dev, result.touches[choice.index], grid, self.opening, result.region)
            except TouchRefused:  # SafeArm refused the way there (e.g. the workspace box): try another
                result.refused_touches += 1
                return False
            new = 0
            for c in outcome.contacts:
                result.cloud.add(c.points, "touch", step, normals=-c.normals)  # surface normals face the finger
                new += len(c)
            contacted, blocked = outcome.contacted, outcome.blocked
            if blocked:
                result.blocked_starts.append(result.touches[choice.index].T_world_gripper_start[:3, 3].copy())
        result.steps.append(Step(choice.kind, choice.index, choice.gain, choice.net, decision_s,
                                 grid.total_entropy(), new, contacted, purpose, blocked))
        if self.on_step is not None:
            self.on_step(result, choice)
        return True


def _grid_and_region(cfg, target: ExplorationTarget) -> tuple[OccupancyGrid, TargetRegion]:
    """The grid over the target's region, its other objects' points marked occupied (the
    segmentation saw them: beams through them are blocked), and the target's region weights."""
    ex = cfg.exploration
    grid = OccupancyGrid(target.region_lo, target.region_hi, ex.voxel_m, clamp=ex.log_odds_clamp,
                         prior=ex.prior_occupancy)
    if len(target.obstacle_points):
        grid.mark_occupied(target.obstacle_points, ex.log_odds_occupied)
    box_lo, box_hi = target.target_box(ex.region_margin_m)
    region = TargetRegion(grid, box_lo, box_hi, falloff_m=ex.target_falloff_m,
                          obstacle_points=target.obstacle_points)
    return grid, region


def _candidates(dev: ExplorationDevices, target: ExplorationTarget, grid: OccupancyGrid, opening: float, rng):
    ex = dev.config.exploration
    centre = 0.5 * (grid.lo + grid.hi)
    views = view_candidates(centre, radius_m=ex.view_radius_m, n=ex.view_candidates, rng=rng, model=dev.panda.model,
                            T_world_base=dev.T_world_panda_base, T_flange_camera=dev.T_flange_camera,
                            q_seed=dev.panda.joint_state().q, elevation_deg=tuple(ex.view_elevation_deg))
    pads = pad_specs(dev.config.gripper, dev.config.tactile, opening, ex.voxel_m)
    touches = touch_candidates(grid.lo, grid.hi, pads, gripper=dev.config.gripper, opening_m=opening,
                               model=dev.ur5.model, T_world_base=dev.T_world_ur5_base,
                               T_tool0_gripper=dev.T_tool0_gripper, q_seed=dev.ur5.joint_state().q,
                               obstacle_points=target.obstacle_points, clearance_m=ex.touch_clearance_m,
                               grid_m=ex.touch_grid_m, standoff_m=ex.touch_standoff_m, envelope=dev.ur5.envelope,
                               axis_xy=target.axis_xy)
    return views, touches


def _bundles(dev: ExplorationDevices, grid: OccupancyGrid, views, touches) -> list:
    """The virtual beams of every candidate: fixed geometry, scored against the changing grid."""
    cam, ex = dev.config.camera, dev.config.exploration
    K, size = cam.intrinsics.K(), (cam.intrinsics.width, cam.intrinsics.height)
    return ([view_bundle(grid, v.T_world_camera, K, size, cam.depth_max_m, ex.score_rays_per_view) for v in views]
            + [sweep_bundle(t.pad_points, t.direction, t.max_travel_m) for t in touches])


def exploration_target(seg, config, selector, *, transparent: bool) -> ExplorationTarget:
    """The explore phase's inputs from a top view's segmentation (world frame, m): the region
    around the target's oriented box, the other objects' points, the target selector per frame."""
    obs = seg.target
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)
    box = obs.obb_centre + (corners * obs.obb_half_extents) @ obs.obb_axes.T
    margin = config.exploration.region_margin_m
    box_lo, box_hi = box.min(axis=0), box.max(axis=0)
    if box_hi[2] - box_lo[2] < MIN_SEEN_HEIGHT_M:  # seen in colour only (glass): no height to go by
        box_lo[2], box_hi[2] = 0.0, max(box_hi[2], config.exploration.unseen_target_height_m)
    lo, hi = box_lo - margin, box_hi + margin
    lo[2] = max(lo[2], 0.0)  # the table top bounds the region from below
    others = [o.points for o in seg.objects if o.has_depth and len(o.points)]
    axis_xy = seg.target_axis_xy if obs.has_depth else None
    return ExplorationTarget(lo, hi, bool(transparent), lambda frame: selector.mask(frame.colour),
                             np.vstack(others) if others else np.zeros((0, 3)), box_lo, box_hi, axis_xy=axis_xy)


class ExplorePhase:
    """The supervisor's explore phase: a top view to find the target, then ``run_exploration``."""

    name = "explore"

    def __init__(self, seed: int = 0):
        self.seed = seed

    def enter(self, ctx) -> None:
        ctx.checkpoint()

    def run(self, ctx) -> dict:
        from controller.phases.devices import declutter_devices, exploration_devices
        from controller.phases.target_watch import moved_during, top_view
        from core.errors import PerceptionError
        from perception.target_selector import make_target_selector

        cell = ctx.devices
        config = cell.config
        view = declutter_devices(cell)
        selector = make_target_selector(config.declutter.target_selector, view.target_mask_source)
        before = top_view(view, config, selector)
        seg = before.seg
        if seg.target is None:
            raise PerceptionError("explore: the target is not in the top view; check the scene or the target selector")
        transparent = bool(ctx.results.get("declutter", {}).get("transparent_target") or False)
        target = exploration_target(seg, config, selector, transparent=transparent)

        def on_step(result, choice):
            ctx.action(choice.kind, index=int(choice.index), expected_gain_bits=round(float(choice.gain), 2))

        result = run_exploration(exploration_devices(cell), target, rng=np.random.default_rng(self.seed),
                                 on_step=on_step)
        touched = any(s.kind == "touch" for s in result.steps)
        moved = moved_during(view, config, selector, before, "exploration") if touched else ""
        cloud = result.cloud
        ctx.record.write_array(self.name, "cloud.npy", cloud.points)
        ctx.record.write_array(self.name, "normals.npy", cloud.normals)
        ctx.record.write_json(self.name, "steps.json", [vars(s) for s in result.steps])
        return {"points": len(cloud), "views": sum(s.kind == "view" for s in result.steps),
                "touches": sum(s.kind == "touch" for s in result.steps), "stopped": result.stopped,
                "blocked_touches": sum(s.blocked for s in result.steps),
                "refused": {"views": result.refused_views, "touches": result.refused_touches},
                "transparent": transparent, "region_lo": target.region_lo, "region_hi": target.region_hi,
                **({"target_moved": True, "reason": moved} if moved else {})}

    def exit(self, ctx) -> None:
        pass
