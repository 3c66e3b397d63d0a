"""The cell supervisor: PackML operating states around the cycle's phases, one event queue,
the run record and resume."""

from core.exports import lazy_exports

_EXPORTS = {
    "PhasePolicy": "engine",
    "Reply": "engine",
    "Supervisor": "engine",
    "CellDevices": "phase",
    "Phase": "phase",
    "PhaseContext": "phase",
    "PhaseInterrupted": "phase",
    "RunRecord": "run_record",
    "atomic_write": "run_record",
    "ACTING": "states",
    "FINAL": "states",
    "TRANSITIONS": "states",
    "Command": "states",
    "Internal": "states",
    "State": "states",
    "next_state": "states",
    "refusal": "states",
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
