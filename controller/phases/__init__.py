"""The supervisor's phases, one module each, wiring only (the algorithms live in perception/, planning/ and
calibration/): ``enter(ctx)``, ``run(ctx) -> summary dict``, ``exit(ctx)``."""
