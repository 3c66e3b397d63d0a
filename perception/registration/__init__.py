"""Registration of a dense model onto a sparse, noisy or partial scene.

``register(model, scene, method="stiqf")`` is the public entry point; it returns a
:class:`Registration` whose ``T`` is ``T_scene_model``, with the distinct hypotheses
found, the filter's covariance and an ambiguity flag; ``touch_disagreement`` scores
candidate touch lines by how well they would tell the hypotheses apart, and
``touch_information`` adds how far from the observed points each line's contact lands.
Methods: S-TIQF (``stiqf``,
the cell's own) and the baselines ``icp``, ``sa_icp``, ``sicp``, ``sa_sicp``, ``cpd``,
``ransac_fpfh`` and ``fgr``. See docs/registration.md.
"""

from .api import register
from .discrimination import TouchDisagreement, touch_disagreement, touch_information
from .methods import METHOD_NAMES
from .result import Hypothesis, PoseCovariance, Registration

__all__ = [
           "METHOD_NAMES",
           "Hypothesis",
           "PoseCovariance",
           "Registration",
           "TouchDisagreement",
           "register",
           "touch_disagreement",
           "touch_information",
]
