"""Phase 5, calibrate: in situ visuo-tactile hand-eye calibration (and the grid baseline) on the cell.

``run.py`` wires views (``views.py``), touches (``touches.py``) and board views (``board_views.py``)
to ``calibration/``; ``phase.py`` is the supervisor's phase; ``files.py`` writes the report;
``sim.py`` sets up the simulated calibration for ``cell calibrate --sim`` and the benchmark.
"""

from controller.phases.calibrate.phase import CalibratePhase
from controller.phases.calibrate.run import METHODS, CalibrationResult, run_calibration

__all__ = ["METHODS", "CalibratePhase", "CalibrationResult", "run_calibration"]
