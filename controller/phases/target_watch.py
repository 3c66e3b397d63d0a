"""Whether the target stayed put through a phase's touches: a top view before them, one after.

A guarded touch feels only what a taxel feels. A finger's bare edge or end, or the other
finger's tip, can meet a part of the target no view has seen, and a finger face laid along a
light target's wall spreads its sliding force (0.47 N for the main job's 120 g mug) over the
whole 65 mm finger, under 0.1 N on every taxel: either way the target slides away unfelt, the
grid then holds it in two places and the estimate is wrong without a sign. The phases that touch compare the target's top view
before and after (``perception.target_motion.Sighting``, ``declutter.target_motion_limit_m``,
the limit declutter's actions keep too).
"""

from perception.target_motion import Sighting, TargetMoved


def top_view(view, config, selector):
    """(Sighting, segmentation) of the target from the top view; ``view``: the declutter devices."""
    from controller.phases.declutter.run import move_to_top_view, observe

    move_to_top_view(view, config)
    frame, _, mask, seg = observe(view, config, selector)
    if seg.target is None:
        return None, seg
    return Sighting(seg.target.points, seg.target.pixels, frame.depth.astype(float) / frame.depth_scale, mask), seg


def check_still(view, config, selector, before: Sighting | None, during: str) -> None:
    """Take the top view again; raise ``TargetMoved`` when the target moved since ``before``."""
    if before is None:
        return
    now, seg = top_view(view, config, selector)
    why = "the target is no longer in the top view" if now is None else before.moved(
        now, config.declutter.target_motion_limit_m)
    if why:
        raise TargetMoved(f"{why} during {during}: a touch pushed it unfelt (no taxel crossed tau_f); "
                          "what was learnt of it no longer holds")
