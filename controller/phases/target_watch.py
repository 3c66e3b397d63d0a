"""Whether the target stayed put through a phase's touches: a top view before them, one after.

A guarded touch feels only what a taxel feels. A finger's bare edge or end, or the other
finger's tip, can meet a part of the target no view has seen, and a finger face laid along a
light target's wall spreads its sliding force (0.47 N for the main job's 120 g mug) over the
whole 65 mm finger, under 0.1 N on every taxel: either way the target slides away unfelt, the
grid then holds it in two places and the estimate is wrong without a sign. The phases that
touch compare the target's top view before and after (``perception.target_motion.Sighting``,
``declutter.target_motion_limit_m``, the limit declutter's actions keep too), from the same
Panda joints: sightings compare only from one camera pose.
"""

from dataclasses import dataclass

import numpy as np

from controller.safety import LimitViolation
from perception.target_motion import Sighting, TargetMoved


@dataclass
class TopView:
    """The target in the top view (None when it is not seen), the segmentation and the Panda's joints there."""

    sighting: Sighting | None
    seg: object
    q: np.ndarray


def top_view(view, config, selector, q=None) -> TopView:
    """Take the top view; ``view``: the declutter devices. With ``q`` (an earlier top view's joints)
    the Panda goes back to exactly those joints, through its home when the direct way is refused
    (from the last exploration view its joint path can meet the arm's own camera)."""
    from controller.phases.declutter.run import move_to_top_view, observe

    if q is None:
        move_to_top_view(view, config)
    else:
        try:
            view.panda.move_joints(q)
        except LimitViolation:
            view.panda.move_joints(config.supervisor.panda_home_q)
            view.panda.move_joints(q)
    frame, _, mask, seg = observe(view, config, selector)
    sighting = None if seg.target is None else Sighting.of(
        seg.target, seg.plane, config.declutter.min_height_m, frame.depth.astype(float) / frame.depth_scale, mask)
    return TopView(sighting, seg, np.array(view.panda.joint_state().q, float))


def check_still(view, config, selector, before: TopView, during: str) -> None:
    """Take the top view again from ``before``'s joints; raise ``TargetMoved`` when the target moved."""
    if before.sighting is None:
        return
    now = top_view(view, config, selector, before.q).sighting
    why = "the target is no longer in the top view" if now is None else before.sighting.moved(
        now, config.declutter.target_motion_limit_m)
    if why:
        raise TargetMoved(f"{why} during {during}: a touch pushed it unfelt (no taxel crossed tau_f); "
                          "what was learnt of it no longer holds")


def moved_during(view, config, selector, before: TopView, during: str) -> str:
    """``check_still`` as ``exploration.on_target_moved`` asks: under "flag" why the target counts as
    moved ('' when it stayed), under "retry" ``TargetMoved`` (the supervisor retries the phase)."""
    try:
        check_still(view, config, selector, before, during)
    except TargetMoved as exc:
        if config.exploration.on_target_moved == "retry":
            raise
        return str(exc)
    return ""
