"""The supervisor's phases, one module each, wiring only: ``enter(ctx)``, ``run(ctx) -> summary dict``, ``exit(ctx)``."""
