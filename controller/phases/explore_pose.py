"""``active_pose``: after the budgeted exploration, touches that tell the pose hypotheses apart.

The estimate is made as the cycle makes it: the shipped network completes the cloud
(``perception.reconstruction.reconstruct``, the reconstruct phase) and S-TIQF with
per-axis scale registers that model onto the cloud (``perception.registration.register``,
the estimate phase). While the registration says ``ambiguous`` and the pose budget
(``exploration.pose_touch_budget``) lasts, the next touch is the candidate whose predicted
first contact differs most across the hypotheses (``touch_disagreement``'s spread of the
predicted contacts, times the share of hypotheses under which it hits: the estimate is
made from the cloud, so a touch that meets nothing cannot change it). With a single hypothesis
the ambiguity is a free motion or too few points, which no pair of hypotheses can
point at: the touch is then the one with the highest expected gain, the points on
another side that the ambiguity test asks for. Touches that would push the target
with a bare finger end (``planning.touches.bare_first``) are never chosen.
"""

import time
from dataclasses import dataclass

import numpy as np

from core.errors import PerceptionError
from core.transforms import apply
from perception.active import Choice
from perception.registration import Registration, register, touch_disagreement
from planning.touches import bare_first


@dataclass
class PoseEstimate:
    """The reconstructed model (canonical orientation, m), its registration onto the cloud and
    the model posed and scaled in the world frame (m), as the estimate phase writes it."""

    model: np.ndarray
    registration: Registration
    posed: np.ndarray


@dataclass
class PoseCheck:
    """One estimate made during ``active_pose``: after ``steps`` actions."""

    steps: int
    ambiguous: bool
    reason: str
    hypotheses: int
    seconds: float  # reconstruct + register
    touch: int | None = None  # the candidate chosen next (None: stopped here)
    disagreement_m: float | None = None  # its score (None: chosen by gain)


def estimate_pose(points_world: np.ndarray, category: str, seed: int = 0) -> PoseEstimate:
    """Reconstruct and register the cloud (world frame, m) as the reconstruct and estimate phases do."""
    from perception.reconstruction import reconstruct

    rec = reconstruct(points_world, category)
    model = rec.points * rec.scale  # canonical orientation, metres: what the estimate phase registers
    reg = register(model, points_world, "stiqf", estimate_scale=True, seed=seed)
    return PoseEstimate(model, reg, apply(reg.T, model * reg.scale))


def discriminate_pose(act, selector, touch_gains, seed: int = 0) -> PoseEstimate | None:
    """Touch where the hypotheses disagree until the estimate is not ambiguous or the budget ends.

    ``act`` executes and records (``explore._Actions``); ``selector`` knows the touches done;
    ``touch_gains()`` gives every touch's expected gain now (bits), for the single-hypothesis
    case. Returns the last estimate (None when the cloud was too small to reconstruct).
    """
    result, ex = act.result, act.dev.config.exploration
    used, estimate = 0, None
    while True:
        t0 = time.perf_counter()
        try:
            estimate = estimate_pose(result.cloud.points, act.target.category, seed)
            reg = estimate.registration
            check = PoseCheck(len(result.steps), bool(reg.ambiguous), reg.ambiguity_reason, len(reg.hypotheses),
                              time.perf_counter() - t0)
        except PerceptionError as exc:  # too few points to reconstruct: ambiguous by any measure
            estimate, check = None, PoseCheck(len(result.steps), True, str(exc), 0, time.perf_counter() - t0)
        result.pose.append(check)
        if not check.ambiguous:
            result.pose_stopped = "not_ambiguous"
            return estimate
        if used >= ex.pose_touch_budget:
            result.pose_stopped = "budget"
            return estimate
        pick = _next_touch(act, selector, touch_gains(), estimate, check)
        if pick is None:
            result.pose_stopped = "no_separating_touch"
            return estimate
        selector.done["touch"].add(pick.index)
        if act.run(pick, check.seconds, purpose="pose"):
            used += 1


def _next_touch(act, selector, gains: np.ndarray, estimate: PoseEstimate | None, check: PoseCheck) -> Choice | None:
    result = act.result
    touches = result.touches
    p_flat = result.grid.probability().reshape(-1) if hasattr(result.grid, "probability") else None
    feasible = np.array([i for i in range(len(touches)) if i not in selector.done["touch"]
                         and not bare_first(result.grid, touches[i], p_flat=p_flat)], int)
    if not len(feasible):
        return None
    if estimate is not None and len(estimate.registration.hypotheses) > 1:
        lines = [touches[i] for i in feasible]
        d = touch_disagreement(estimate.model, estimate.registration.hypotheses,
                               np.array([t.start for t in lines]), np.array([t.direction for t in lines]))
        # Only a contact changes the estimate (it is made from the cloud's points): the spread of
        # the predicted contacts counts as often as the line hits. Lines hitting under some
        # hypotheses only (``score``'s split term) missed the real object five times in five.
        useful = d.spread * d.hit_fraction
        k = int(np.argmax(useful))
        if useful[k] > 0:
            i = int(feasible[k])
            check.touch, check.disagreement_m = i, float(useful[k])
            return Choice("touch", i, float(gains[i]), float(gains[i] - selector.costs.touch))
    i = int(feasible[np.argmax(gains[feasible])])
    check.touch = i
    return Choice("touch", i, float(gains[i]), float(gains[i] - selector.costs.touch))
