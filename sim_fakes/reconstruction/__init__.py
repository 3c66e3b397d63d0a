"""Training data for the reconstruction network: procedural category instances and their
partial visuo-tactile views, deterministic from a seed."""

from core.exports import lazy_exports

_EXPORTS = {
    "TrainingStream": "batches",
    "validation_batches": "batches",
    "DATA_VERSION": "data",
    "Budget": "data",
    "make_instance_and_truth": "data",
    "sample": "data",
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
