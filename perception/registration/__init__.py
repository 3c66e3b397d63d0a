"""Registration of a dense model onto a sparse, noisy or partial scene.

``register(model, scene, method="stiqf")`` is the public entry point; it returns a
:class:`Registration` whose ``T`` is ``T_scene_model``. Methods: S-TIQF (``stiqf``,
the cell's own) and the baselines ``icp``, ``sa_icp``, ``sicp``, ``cpd``,
``ransac_fpfh`` and ``fgr``. See docs/registration.md.
"""

from .api import register
from .methods import METHOD_NAMES
from .result import Registration

__all__ = ["register", "Registration", "METHOD_NAMES"]
