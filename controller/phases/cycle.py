"""The cycle's phases in order, for ``cell run`` (``controller.cycle``): declutter, explore,
reconstruct, estimate, then ``supervisor.ambiguity_rounds`` rounds of separating touches,
reconstruct and estimate that run only while the estimate is ambiguous
(``controller.phases.rounds``), then calibrate when configured."""

from controller.phases.declutter import DeclutterPhase
from controller.phases.estimate import EstimatePhase
from controller.phases.explore import ExplorePhase
from controller.phases.reconstruct import ReconstructPhase
from controller.phases.separate import SeparatingTouchesPhase


def cycle_phases(config, job, devices) -> list:
    phases = [DeclutterPhase(), ExplorePhase(job.seed), ReconstructPhase(job.category), EstimatePhase(job.seed)]
    for round_ in range(1, config.supervisor.ambiguity_rounds + 1):
        phases += [SeparatingTouchesPhase(round_), ReconstructPhase(job.category, round_),
                   EstimatePhase(job.seed, round_)]
    if config.supervisor.calibrate:
        from controller.phases.calibrate import CalibratePhase

        phases.append(CalibratePhase(job.seed))
    return phases
