"""The tactile log: object-centric interaction records on the surface of a tracked object.

For every frame, every point p of the object's model M gets one interaction type
(``none``, ``grasped``, ``on``, ``in``, ``under``; :mod:`.types`) from the frame's cloud,
the tracked pose and the hand keypoints (:mod:`.frame`); the types accumulate per point
over time (:mod:`.log`), the single-task assumption keeps one object-contact type per
sequence, and the result is exported as a coloured PLY, an NPZ and a PNG strip
(:mod:`.export`). :func:`run_log` wires a frame sequence through the PSO tracker
(``perception.tracking``) and the labelling. docs/tactile_log.md gives the rules.
"""

from .frame import FrameLabels, LogParams, label_frame
from .log import TactileLog, single_task
from .pipeline import FrameInput, LogRun, run_log
from .types import GRASPED, IN, NONE, OBJECT_TYPES, ON, TYPE_COLOURS, TYPE_NAMES, UNDER

__all__ = ["FrameInput", "FrameLabels", "GRASPED", "IN", "LogParams", "LogRun", "NONE", "OBJECT_TYPES", "ON",
           "TYPE_COLOURS", "TYPE_NAMES", "TactileLog", "UNDER", "label_frame", "run_log", "single_task"]
