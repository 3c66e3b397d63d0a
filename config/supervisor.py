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
    calibrate: bool = True  # run the calibration phase at the end of the cycle
    # Operator confirmations (the real cell asks before the first touch and the first grasp).
    confirm_before_first_touch: bool = False
    confirm_timeout_s: PositiveFloat | None = None  # None: wait for the operator as long as it takes
    # Back to explore when the estimate comes back ambiguous, at most this many times.
    ambiguity_rounds: Annotated[int, Field(ge=0, le=10)] = 2
    # Simulated cell only: robot time runs this many times faster than wall time.
    sim_time_scale: Annotated[float, Field(gt=0, le=50)] = 1.0
    runs_dir: str = "runs"
    # What a held cell does when nobody can answer (no terminal): wait, or end the process held
    # (the run directory stays resumable; the state is not escalated).
    on_hold: Literal["wait", "exit", "auto"] = "auto"
