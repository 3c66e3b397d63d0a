"""Phase 1, declutter: free the target with the fewest actions, in a closed loop.

Each round: take the top view, segment it, build the declutter graph, plan the
fewest removals (``policy="graph"``) or the largest removable object first
(``policy="largest_first"``, the baseline), check the first action that can be
executed (grasp preferred, push when the grasp does not check out or already
failed on that object), execute it, and look again. Each new view is also compared
with the last one for the target's own displacement (``perception.target_motion``):
a target seen to move more than ``target_motion_limit_m`` ends the phase held, since
the scene no longer is what was planned on and a moved target needs the operator's
eye. The round ends with an
``Outcome`` and a one-line reason, never a traceback; every file written on the
way stays (docs/declutter.md).
"""

import time
import traceback
from dataclasses import dataclass, field
from enum import Enum
from pathlib import Path

import numpy as np

from config.schema import CellConfig
from controller.phases.declutter import files
from controller.phases.declutter.devices import DeclutterDevices
from controller.phases.declutter.execute import ActionRecord, execute
from core.errors import CellError, ConfigError
from core.polygons import intersection_area, polygon_area
from core.transforms import invert, look_at
from perception.declutter_graph import build_graph, graph_to_json, largest_first_removals, lying_on, plan_removals
from perception.segmentation import Segmentation, segment_top_view
from perception.target_motion import MIN_POINTS, VACATED_MAX, Sighting
from perception.target_selector import TargetSelector, make_target_selector
from perception.transparency import assess_transparency
from planning.declutter_actions import RETRIES_PER_KIND, ActionContext, plan_removal

POLICIES = ("graph", "largest_first")
SAME_OBJECT_OVERLAP = 0.5  # footprint overlap (of the smaller) that says "the object acted on is still there"


class Outcome(str, Enum):
    FREED = "freed"
    EMPTY_TABLE = "empty_table"
    TARGET_NOT_FOUND = "target_not_found"
    TARGET_HIDDEN = "target_hidden"
    CANNOT_REMOVE = "cannot_remove"
    BUDGET_EXHAUSTED = "budget_exhausted"
    HELD = "held"  # a device fault or safety stop: the cell is in a safe hold

    @property
    def operator_action(self) -> str:
        return {"freed": "continue", "empty_table": "ask_operator", "target_not_found": "ask_operator",
                "target_hidden": "ask_operator", "cannot_remove": "ask_operator",
                "budget_exhausted": "ask_operator", "held": "abort"}[self.value]


@dataclass
class DeclutterResult:
    """How the phase ended; ``first_plan`` is the plan from the first view (object names, in order)."""

    outcome: Outcome
    reason: str
    out_dir: Path
    actions: list[ActionRecord] = field(default_factory=list)
    views: int = 0
    first_plan: list[str] = field(default_factory=list)
    transparency: dict | None = None
    wall_s: float = 0.0

    @property
    def freed(self) -> bool:
        return self.outcome is Outcome.FREED

    def to_json(self) -> dict:
        return {"outcome": self.outcome.value, "reason": self.reason, "next": self.outcome.operator_action,
                "actions": [a.to_json() for a in self.actions], "views": self.views, "first_plan": self.first_plan,
                "transparency": self.transparency, "wall_s": round(self.wall_s, 3)}


class _Ended(Exception):
    def __init__(self, outcome: Outcome, reason: str):
        super().__init__(reason)
        self.outcome, self.reason = outcome, reason


def move_to_top_view(devices: DeclutterDevices, config: CellConfig) -> np.ndarray:
    """Point the viewer's camera at the table from the configured eye; returns T_world_camera."""
    d = config.declutter
    T_world_camera = look_at(np.array(d.top_view_eye_m), np.array(d.top_view_look_at_m))
    T_base_flange = invert(devices.T_world_panda_base) @ T_world_camera @ invert(devices.T_flange_camera)
    devices.panda.move_pose(T_base_flange)
    return devices.T_world_camera()


def observe(devices: DeclutterDevices, config: CellConfig, selector: TargetSelector):
    """One top view: (frame, T_world_camera, target mask, segmentation)."""
    frame = devices.camera.capture(timeout_s=config.camera.frame_timeout_s)
    T_world_camera = devices.T_world_camera()
    mask = selector.mask(frame.colour)
    seg = segment_top_view(frame.depth, frame.colour, devices.camera.intrinsics().K(), frame.depth_scale,
                           T_world_camera, mask, config.declutter, depth_min_m=config.camera.depth_min_m,
                           depth_max_m=config.camera.depth_max_m, distortion=config.camera.intrinsics.distortion)
    return frame, T_world_camera, mask, seg


def _check_target(seg: Segmentation, mask, selector: TargetSelector, first: bool) -> None:
    if seg.target_mask_pixels == 0:
        if first and not seg.objects:
            raise _Ended(Outcome.EMPTY_TABLE, "the table is empty in the top view: nothing to declutter and no target")
        if mask is not None and selector.knows_presence:
            raise _Ended(Outcome.TARGET_HIDDEN, f"the target is in the scene but fully hidden in the top view "
                                                f"({len(seg.objects)} objects seen); ask the operator to uncover it")
        raise _Ended(Outcome.TARGET_NOT_FOUND, f"the target selector found no target pixel in the top view "
                                               f"({len(seg.objects)} objects seen); check the target or the selector")
    if seg.target is None:
        raise _Ended(Outcome.TARGET_HIDDEN, f"only {seg.target_mask_pixels} target pixels are visible (fewer than "
                                            f"declutter.min_target_pixels): the target is hidden under other "
                                            "objects; ask the operator to uncover it")


def _same_place(a: np.ndarray, b: np.ndarray) -> bool:
    small = min(polygon_area(a), polygon_area(b))
    return small > 0 and intersection_area(a, b) >= SAME_OBJECT_OVERLAP * small


class _Round:
    """One declutter run's state: devices, config, the action history."""

    def __init__(self, devices: DeclutterDevices, config: CellConfig, out_dir: Path, policy: str):
        self.devices, self.config, self.out, self.policy = devices, config, out_dir, policy
        self.history: list[tuple[np.ndarray, ActionRecord]] = []
        self.views = 0
        self.selector: TargetSelector | None = None
        self.checked: dict = {}
        self.target_points: Sighting | None = None  # the target in the reference view

    def context(self) -> ActionContext:
        c = self.config
        return ActionContext(self.devices.ur5.model, self.devices.T_world_ur5_base, self.devices.T_tool0_gripper,
                             c.gripper, c.declutter, c.ur5.workspace, tuple(c.geometry.table.size_xy),
                             self.devices.ur5.joint_state().q, self.devices.ur5.envelope)

    def order(self, graph) -> list[str]:
        if self.policy == "largest_first":
            return largest_first_removals(graph)
        return [r.name for r in plan_removals(graph)]

    def failed_kinds(self, footprint: np.ndarray) -> list[str]:
        return [rec.kind for fp, rec in self.history if _same_place(fp, footprint)]

    def check(self, seg: Segmentation, graph, order: list[str]) -> dict:
        """A checked action (or the reason there is none) for every object in ``order``; the graph's
        nodes and edges get the action kind (``grasp``, ``push``, ``none``)."""
        by_name = {o.name: o for o in seg.all_objects}
        ctx, checked = self.context(), {}
        for name in order:
            obj = by_name[name]
            tried = self.failed_kinds(obj.footprint)
            prefer = "push" if tried and tried[-1] == "grasp" else "grasp"
            spent = tuple(k for k in ("grasp", "push") if tried.count(k) >= RETRIES_PER_KIND)
            others = [o for o in seg.all_objects if o.name != name]
            checked[name] = plan_removal(obj, others, seg.target, ctx, prefer=prefer, spent=spent)
            kind = checked[name][0].kind if checked[name][0] is not None else "none"
            graph.nodes[name]["action"] = kind
            for succ in graph.successors(name):
                graph.edges[name, succ]["action"] = kind
        return checked

    def choose(self, seg: Segmentation, graph, order: list[str], checked: dict):
        """The first object in ``order`` that may go now and has a checked action: (plan, obs)."""
        by_name = {o.name: o for o in seg.all_objects}
        reasons = []
        for name in order:
            if lying_on(graph, name):  # something still lies on it: that goes first
                continue
            plan, why = checked[name]
            if plan is not None:
                return plan, by_name[name]
            reasons.append(why)
        raise _Ended(Outcome.CANNOT_REMOVE, "no blocking object can be grasped or pushed: " + "; ".join(reasons))

    def check_target_motion(self, seg: Segmentation, depth_m: np.ndarray, mask) -> None:
        """Compare the target's points with the last view that showed enough of them (the target should
        never move, so any earlier view is a reference), leaving out those now hidden behind something
        nearer the camera; a shift over the limit ends the phase held."""
        previous = self.target_points
        now = Sighting.of(seg.target, seg.plane, self.config.declutter.min_height_m, depth_m, np.asarray(mask, bool))
        if previous is None or len(now.points) >= MIN_POINTS:
            self.target_points = now
        if previous is None or not self.history:
            return
        shift, vacated = previous.motion_to(now)
        record = self.history[-1][1]
        record.target_shift_m = shift
        limit = self.config.declutter.target_motion_limit_m
        if np.isfinite(vacated) and vacated > VACATED_MAX:
            raise _Ended(Outcome.HELD, f"the target left {vacated:.0%} of where it was seen before action "
                                       f"{record.index} ({record.kind} {record.name}): it moved; the cell stops "
                                       "for the operator to check the scene")
        if np.isfinite(shift) and shift > limit:
            raise _Ended(Outcome.HELD, f"the target moved {shift * 1000:.0f} mm during action {record.index} "
                                       f"({record.kind} {record.name}), over declutter.target_motion_limit_m "
                                       f"({limit * 1000:.0f} mm): the cell stops for the operator to check the scene")

    def step(self, index: int):
        frame, T_world_camera, mask, seg = observe(self.devices, self.config, self.selector)
        files.write_view(self.out, index, frame, seg, T_world_camera, self.devices.camera.intrinsics().K())
        self.views = index + 1
        _check_target(seg, mask, self.selector, first=index == 0)
        self.check_target_motion(seg, frame.depth.astype(float) / frame.depth_scale, mask)
        graph = build_graph(seg.all_objects, self.config.declutter)
        order = self.order(graph)
        self.checked = self.check(seg, graph, order)
        return frame, T_world_camera, mask, seg, graph, order


def run_declutter(devices: DeclutterDevices, config: CellConfig, out_dir, *, policy: str = "graph",
                  selector: TargetSelector | None = None) -> DeclutterResult:
    """Free the target (see the module docstring); writes graph, plan and views under ``out_dir``."""
    if policy not in POLICIES:
        raise ConfigError(f"policy={policy!r}: choose one of {POLICIES}")
    t0 = time.monotonic()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    result = DeclutterResult(Outcome.HELD, "not started", out)
    rnd = _Round(devices, config, out, policy)
    try:
        rnd.selector = selector or make_target_selector(config.declutter.target_selector, devices.target_mask_source)
        _declutter_loop(rnd, result)
    except _Ended as end:
        if end.outcome is Outcome.HELD:
            devices.hold()
        result.outcome, result.reason = end.outcome, end.reason
    except CellError as exc:  # safety stop, device fault, unusable perception: hold the cell
        devices.hold()
        result.outcome, result.reason = Outcome.HELD, f"{type(exc).__name__}: {exc}".splitlines()[0]
    except Exception as exc:  # noqa: BLE001 - a supervisor phase ends with a reason, never a traceback
        devices.hold()
        result.outcome, result.reason = Outcome.HELD, f"internal error {type(exc).__name__}: {exc}".splitlines()[0]
        (out / "internal_error.txt").write_text(traceback.format_exc())  # for whoever fixes it
    result.views = rnd.views
    result.wall_s = time.monotonic() - t0
    files.write_json(out / "result.json", result.to_json())
    return result


def _declutter_loop(rnd: _Round, result: DeclutterResult) -> None:
    devices, config = rnd.devices, rnd.config
    home = devices.ur5.joint_state().q
    if not devices.gripper.status().activated:
        devices.gripper.activate()
    move_to_top_view(devices, config)
    for index in range(config.declutter.action_budget + 1):
        frame, T_world_camera, mask, seg, graph, order = rnd.step(index)
        if index == 0:
            result.first_plan = order
            result.transparency = assess_transparency(mask, frame.depth, config.declutter.transparency_iou_threshold,
                                                      surface=seg.target_surface).to_json()
            files.write_graph(rnd.out, "graph", frame, seg, graph, order, T_world_camera,
                              devices.camera.intrinsics().K())
        files.write_json(rnd.out / f"graph_{index:02d}.json", {**graph_to_json(graph), "plan": order})
        if not order:
            raise _Ended(Outcome.FREED, f"the target has no overlap or proximity edge after {len(result.actions)} "
                                        "actions")
        if len(result.actions) >= config.declutter.action_budget:
            raise _Ended(Outcome.BUDGET_EXHAUSTED, f"{len(result.actions)} actions (the budget) did not free the "
                                                   f"target; still in the way: {', '.join(order)}")
        plan, obj = rnd.choose(seg, graph, order, rnd.checked)
        record = execute(plan, devices, len(result.actions) + 1)
        result.actions.append(record)
        rnd.history.append((obj.footprint, record))
        devices.ur5.move_joints(home, speed_scale=0.5)  # out of the camera's view
