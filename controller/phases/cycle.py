"""The cycle's phases in order, for ``cell run`` (``controller.cycle``)."""

from controller.phases.declutter import DeclutterPhase
from controller.phases.estimate import EstimatePhase
from controller.phases.explore import ExplorePhase
from controller.phases.reconstruct import ReconstructPhase


def cycle_phases(config, job, devices) -> list:
    phases = [DeclutterPhase(), ExplorePhase(job.seed), ReconstructPhase(job.category), EstimatePhase(job.seed)]
    if config.supervisor.calibrate:
        from controller.phases.calibrate import CalibratePhase

        phases.append(CalibratePhase(job.seed))
    return phases
