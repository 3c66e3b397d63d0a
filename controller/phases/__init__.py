"""The supervisor's phases, one module each, wiring only (the algorithms live in perception/, planning/ and
calibration/): ``enter(ctx)``, ``run(ctx) -> summary dict``, ``exit(ctx)``."""


def cycle_phases(config, job, devices) -> list:
    """The phases of one cycle: declutter, explore, reconstruct, estimate[, calibrate]."""
    from controller.phases.cycle import cycle_phases as phases

    return phases(config, job, devices)
