"""The ambiguity loop's explore round (``explore.rN``): touches that tell the pose hypotheses apart.

Wiring only. When the estimate before it came back ambiguous, the phase finds the target
again in a top view (as the explore phase does), builds the reachable touch candidates
around it (``planning.touches``), scores every candidate by how far apart the hypotheses
predict its contact and how far from the observed points it lands
(``perception.registration.touch_information``, along the line of the pad's centre),
and executes the ``supervisor.ambiguity_touches`` best ones with the
explore phase's guarded touch. The round's cloud is the earlier cloud plus the new
contacts; ``reconstruct.rN`` and ``estimate.rN`` then run on it (and record ``skipped`` when the
touches added no point: the same cloud gives the same estimate, and the loop ends). When the
estimate was not ambiguous the phase records ``skipped`` and moves nothing.

Writes ``cloud.npy``, ``normals.npy`` (world frame, m; the earlier points first) and
``touches.json`` (each executed touch: its score, whether it met the target, new points).
"""

import numpy as np

from controller.phases.estimate import model_in_metres
from controller.phases.rounds import round_name, skipped
from core.errors import PerceptionError
from perception.registration import Hypothesis, touch_information
from perception.registration.discrimination import contact_radius_of


class SeparatingTouchesPhase:
    def __init__(self, round_: int):
        if round_ < 1:
            raise ValueError(f"round_={round_}: the separating touches run in rounds 1.. (round 0 is explore)")
        self.round = round_
        self.name = round_name("explore", round_)
        self.previous = {stage: round_name(stage, round_ - 1) for stage in ("explore", "reconstruct", "estimate")}

    def enter(self, ctx) -> None:
        ctx.checkpoint()

    def run(self, ctx) -> dict:
        estimate = ctx.results.get(self.previous["estimate"]) or {}
        if skipped(estimate):  # the round before ended the loop (nothing new, or not ambiguous)
            return {"skipped": True, "reason": f"{self.previous['estimate']} was skipped: {estimate.get('reason', '')}"}
        if not estimate.get("ambiguous"):
            return {"skipped": True, "reason": f"{self.previous['estimate']} is not ambiguous"}
        pose = ctx.record.read_json(self.previous["estimate"], "pose.json")
        hypotheses = [Hypothesis(np.asarray(h["T_world_model"]), np.asarray(h["scale"]), h["cost"], h["inlier_ratio"])
                      for h in pose["hypotheses"]]
        model = model_in_metres(ctx.record, self.previous["reconstruct"])
        cloud = ctx.record.read_array(self.previous["explore"], "cloud.npy")
        normals = ctx.record.read_array(self.previous["explore"], "normals.npy")
        touched, moved = self._touch(ctx, model, hypotheses, cloud)
        contacts = [c for _, outcome in touched for c in outcome.contacts]
        if contacts:  # surface normals face the finger, as in the explore phase
            cloud = np.vstack([cloud, *(c.points for c in contacts)])
            normals = np.vstack([normals, *(-c.normals for c in contacts)])
        records = [record for record, _ in touched]
        ctx.record.write_array(self.name, "cloud.npy", cloud)
        ctx.record.write_array(self.name, "normals.npy", normals)
        ctx.record.write_json(self.name, "touches.json", records)
        return {"touches": len(records), "contacted": sum(r["contacted"] for r in records),
                "points": len(cloud), "new_points": sum(r["new_points"] for r in records),
                "ambiguity_reason": estimate.get("ambiguity_reason", ""), "hypotheses": len(pose["hypotheses"]),
                **({"target_moved": True, "reason": moved} if moved else {})}

    def _touch(self, ctx, model: np.ndarray, hypotheses: list,
               cloud: np.ndarray) -> tuple[list[tuple[dict, object]], str]:
        """Execute the best-separating touches: ((record, TouchOutcome) per executed touch, why the
        target counts as moved by them or ''), as the explore phase flags it (``on_target_moved``)."""
        from controller.phases.explore_actions import TouchRefused, execute_touch, prepare_touching

        config = ctx.devices.config
        dev, target, watch = _devices_and_target(ctx)
        grid = _grid(config, target)
        opening = prepare_touching(dev)
        candidates = _touch_candidates(dev, target, grid, opening)
        if not candidates:
            raise PerceptionError(f"{self.name}: no reachable touch candidate around the target; the estimate "
                                  "stays ambiguous (check the region or the arm's envelope)")
        # One line per candidate, its pad's centre, and a contact radius of the pads' size: a pad meets
        # the surface anywhere over its area (scoring every pad sample's line costs 20x more).
        pad_radius = float(np.median([np.sqrt(((c.pad_points - c.start) ** 2).sum(axis=1).mean())
                                      for c in candidates]))
        scores = touch_information(model, hypotheses, np.array([c.start for c in candidates]),
                                   np.array([c.direction for c in candidates]), cloud,
                                   contact_radius=max(pad_radius, contact_radius_of(model)))
        done = []
        for index in np.argsort(-scores):
            if len(done) >= config.supervisor.ambiguity_touches or scores[index] <= 0.0:
                break  # no further line that would tell anything new
            ctx.action("touch", index=int(index), disagreement_m=round(float(scores[index]), 4))
            try:
                outcome = execute_touch(dev, candidates[int(index)], grid, opening)
            except TouchRefused:  # SafeArm refused the way there: the next best candidate
                continue
            done.append(({"index": int(index), "disagreement_m": round(float(scores[index]), 5),
                          "contacted": bool(outcome.contacted), "blocked": bool(outcome.blocked),
                          "new_points": sum(len(c) for c in outcome.contacts)}, outcome))
        return done, watch(f"{self.name}'s touches") if done else ""

    def exit(self, ctx) -> None:
        pass


def _devices_and_target(ctx):
    """The exploration devices, the target found again in a top view (world frame, m), and
    ``watch(during)``: the top view again and why the target counts as moved ('' when it stayed;
    ``target_watch.moved_during``)."""
    from controller.phases.devices import declutter_devices, exploration_devices
    from controller.phases.explore import exploration_target
    from controller.phases.target_watch import moved_during, top_view
    from perception.target_selector import make_target_selector

    cell = ctx.devices
    view = declutter_devices(cell)
    selector = make_target_selector(cell.config.declutter.target_selector, view.target_mask_source)
    before = top_view(view, cell.config, selector)
    seg = before.seg
    if seg.target is None:
        raise PerceptionError("the target is not in the top view any more; check the scene (did a touch move it?)")
    transparent = bool(ctx.results.get("explore", {}).get("transparent"))
    watch = lambda during: moved_during(view, cell.config, selector, before, during)  # noqa: E731
    return exploration_devices(cell), exploration_target(seg, cell.config, selector, transparent=transparent), watch


def _grid(config, target):
    from perception.occupancy import OccupancyGrid

    ex = config.exploration
    return OccupancyGrid(target.region_lo, target.region_hi, ex.voxel_m, clamp=ex.log_odds_clamp,
                         prior=ex.prior_occupancy)


def _touch_candidates(dev, target, grid, opening: float) -> list:
    from planning.touches import pad_specs, touch_candidates

    ex = dev.config.exploration
    pads = pad_specs(dev.config.gripper, dev.config.tactile, opening, ex.voxel_m)
    return touch_candidates(grid.lo, grid.hi, pads, gripper=dev.config.gripper, opening_m=opening,
                            model=dev.ur5.model, T_world_base=dev.T_world_ur5_base,
                            T_tool0_gripper=dev.T_tool0_gripper, q_seed=dev.ur5.joint_state().q,
                            obstacle_points=target.obstacle_points, clearance_m=ex.touch_clearance_m,
                            grid_m=ex.touch_grid_m, standoff_m=ex.touch_standoff_m, envelope=dev.ur5.envelope,
                            axis_xy=target.axis_xy)
