"""The ambiguity loop's phases by name: which estimate is the cycle's answer, how often it looped.

When the estimate comes back ambiguous the cycle goes back to explore for touches that tell
the pose hypotheses apart, then reconstructs and estimates again, at most
``supervisor.ambiguity_rounds`` times. Each round is three phases of its own, so the run
record keeps every round's outputs apart and ``--resume`` continues inside the loop:

    declutter, explore, reconstruct, estimate,
    explore.r1, reconstruct.r1, estimate.r1,  ...  explore.rN, reconstruct.rN, estimate.rN

A round's phases run only when the estimate before them was ambiguous; otherwise they record
``skipped`` and take no action (the supervisor still marks them done, so resume skips them).
"""

ROUND_STAGES = ("explore", "reconstruct", "estimate")


def round_name(stage: str, round_: int) -> str:
    """``explore`` in round 0 (the cycle's own phase), ``explore.r1`` in the first extra round."""
    return stage if round_ == 0 else f"{stage}.r{round_}"


def stage_of(name: str) -> str:
    """The phase kind of a phase name: ``estimate.r2`` -> ``estimate`` (its limits in the config)."""
    return name.split(".r")[0]


def round_names(rounds: int) -> list[str]:
    """The extra rounds' phase names, in order."""
    return [round_name(stage, r) for r in range(1, rounds + 1) for stage in ROUND_STAGES]


def skipped(summary: dict | None) -> bool:
    return bool(summary and summary.get("skipped"))


def final_estimate(results: dict[str, dict]) -> str | None:
    """The name of the estimate phase whose answer stands: the last one that ran (not skipped)."""
    ran = [name for name, summary in results.items() if stage_of(name) == "estimate" and not skipped(summary)]
    return max(ran, key=_round_of) if ran else None


def ambiguity_rounds(results: dict[str, dict]) -> int:
    """How often the cycle went back to explore because its estimate was ambiguous."""
    return sum(1 for name, summary in results.items()
               if stage_of(name) == "explore" and _round_of(name) > 0 and not skipped(summary))


def _round_of(name: str) -> int:
    return int(name.split(".r")[1]) if ".r" in name else 0
