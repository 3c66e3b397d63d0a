"""The supervisor's section of the configuration: phase timeouts and retries, operator
confirmations, the ambiguity loop and the simulated time scale."""

from typing import Annotated, Literal

from pydantic import Field, PositiveFloat

from config.base import Section

PHASES = ("declutter", "explore", "reconstruct", "estimate", "calibrate")
PhaseName = Literal["declutter", "explore", "reconstruct", "estimate", "calibrate"]


class PhaseLimits(Section):
    """How long one attempt of a phase may take (s of wall time) and how often it is retried."""

    timeout_s: PositiveFloat = 300.0
    retries: Annotated[int, Field(ge=0, le=5)] = 1


class SupervisorConfig(Section):
    """What the supervisor runs and how it guards it."""

    phases: dict[PhaseName, PhaseLimits] = {p: PhaseLimits() for p in PHASES}
    calibrate: bool = False  # run the calibration phase at the end of the cycle
    # Operator confirmations (the real cell asks before the first touch and the first grasp).
    confirm_before_first_touch: bool = False
    confirm_timeout_s: PositiveFloat | None = None  # None: wait for the operator as long as it takes
    # Back to explore when the estimate comes back ambiguous, at most this many times.
    ambiguity_rounds: Annotated[int, Field(ge=0, le=10)] = 2
    # Touches per such round, the candidates whose predicted contacts differ most across the hypotheses.
    ambiguity_touches: Annotated[int, Field(ge=1, le=20)] = 3
    # Simulated cell only: robot time runs this many times faster than wall time.
    sim_time_scale: Annotated[float, Field(gt=0, le=50)] = 1.0
    runs_dir: str = "runs"
    # Safe home joint positions (rad), where stop and abort send the arms: the UR5 folded above
    # its base, the Panda in its ready pose (the simulated cell starts there too).
    ur5_home_q: Annotated[list[float], Field(min_length=6, max_length=6)] = [1.5707963, -1.9, 1.9, -1.57, -1.5708, 0.0]
    panda_home_q: Annotated[list[float], Field(min_length=7, max_length=7)] = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571,
                                                                              0.785]
    # What a held cell does when nobody can answer (no terminal): wait, or end the process held
    # (the run directory stays resumable; the state is not escalated).
    on_hold: Literal["wait", "exit", "auto"] = "auto"
