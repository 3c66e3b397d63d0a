"""Package exports that load their inner module on first use (PEP 562).

Each device package's ``__init__`` names its public API, so the rest of the code
imports ``from drivers.ur5 import UR5Driver`` and never reaches into inner files.
The exports are lazy because many of these packages are entered by small child
processes (the fake UR controller, the camera worker, the tactile feed) that must
start in a fraction of a second: an eager ``__init__`` would import the whole
family, the simulated world and Pinocchio with it, into every one of them.
"""

from importlib import import_module


def lazy_exports(package: str, exports: dict[str, str]):
    """``(__getattr__, __dir__)`` for ``package``; ``exports`` maps name -> inner module (relative)."""

    def __getattr__(name: str):
        module = exports.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(import_module(f".{module}", package), name)
        globals_of(package)[name] = value  # cached: the next lookup is a plain attribute
        return value

    def __dir__():
        return sorted(set(globals_of(package)) | set(exports))

    return __getattr__, __dir__


def globals_of(package: str) -> dict:
    import sys

    return vars(sys.modules[package])
