"""Category-level shape completion: sparse visuo-tactile cloud -> dense canonical model.

Phase 3 of the cycle (docs/reconstruction.md). Pure computation: the network
(``network``), its loss (``chamfer``), the input normalisation shared by training
and inference (``canonical``), the training loop fed by any batch callable
(``train``), checkpoints checked against the code (``checkpoint``) and the one
call the cell makes, :func:`reconstruct` (``api``).

torch is imported lazily by the modules that need it, so ``canonical`` and this
package stay importable by lightweight code paths.
"""

from perception.reconstruction.canonical import Normalisation, normalise

__all__ = ["Normalisation", "Reconstruction", "normalise", "reconstruct"]


def __getattr__(name):
    # The api module pulls in torch; only import it when someone asks for it.
    if name in ("reconstruct", "Reconstruction"):
        from perception.reconstruction import api

        return getattr(api, name)
    raise AttributeError(name)
