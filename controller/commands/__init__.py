"""Sub-commands of ``cell`` beyond the core ones, one module per command group.

Each module defines ``register(subparsers)``, which adds its parsers and sets
``func`` on them; ``controller.cli`` discovers the modules here, so a new
command needs no edit elsewhere.
"""
