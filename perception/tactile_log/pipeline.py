"""One pass over a frame sequence: track the object, label every frame, accumulate the log."""

import time
from dataclasses import dataclass, field
from typing import Callable, Iterable

import numpy as np

from core.errors import PerceptionError
from perception.cloud import depth_to_cloud
from perception.keypoints import lift_keypoints
from perception.tracking import PSOParams, PSOTracker

from .frame import LogParams, label_frame
from .log import TactileLog, single_task


@dataclass(frozen=True)
class FrameInput:
    """One frame as the log needs it (camera frame throughout).

    ``keypoints`` are 2D hand keypoints (K,3: x px, y px, confidence) to lift with this
    frame's depth; ``hand_points`` are 3D hand points known otherwise (the robot's
    fingers from kinematics). Either, both or neither may be given.
    """

    t_s: float
    depth_m: np.ndarray            # (H,W) metres, 0 = no reading
    gravity: np.ndarray            # (3,) unit, camera frame
    colour: np.ndarray | None = None
    keypoints: np.ndarray | None = None
    hand_points: np.ndarray | None = None


@dataclass
class LogRun:
    """The log of a sequence, with the tracked poses and timing."""

    log: TactileLog
    poses: list = field(default_factory=list)       # T_camera_object per frame
    hands: list = field(default_factory=list)       # (M,3) hand points used per frame
    seconds: float = 0.0                            # wall time: reading, tracking, labelling
    cpu_seconds: float = 0.0                        # CPU time of this process over the same span

    @property
    def fps(self) -> float:
        return len(self.poses) / self.seconds if self.seconds > 0 else float("nan")

    def sta(self) -> tuple[np.ndarray, int | None]:
        """The (T,N) labels under the single-task assumption and the dominant type."""
        return single_task(self.log.labels)


def hand_points_of(frame: FrameInput, K: np.ndarray) -> np.ndarray | None:
    """The frame's 3D hand points: the given ones plus the lifted 2D keypoints."""
    parts = []
    if frame.hand_points is not None:
        parts.append(np.asarray(frame.hand_points, float).reshape(-1, 3))
    if frame.keypoints is not None and len(frame.keypoints):
        parts.append(lift_keypoints(frame.keypoints, frame.depth_m, K))
    return np.vstack(parts) if parts else None


def run_log(frames: Iterable[FrameInput], model: np.ndarray, K: np.ndarray, T_first: np.ndarray, *,
            params: LogParams = LogParams(), pso: PSOParams = PSOParams(), seed: int = 0, cloud_stride: int = 2,
            surface: np.ndarray | None = None, progress: Callable[[int], None] | None = None) -> LogRun:
    """Track from ``T_first`` (the first frame's T_camera_object) and log every frame.

    ``model`` (N,3) object-frame points (m) carry the log; ``surface`` (object frame), a
    denser sampling of the same object, serves the model subtraction (default: ``model``).
    ``K`` the 3x3 pinhole intrinsics of the depth image. ``progress(i)`` is called after frame i.
    """
    model = np.asarray(model, float)
    tracker = PSOTracker(model, K, T_first, params=pso, seed=seed)
    run = LogRun(TactileLog(model))
    start, cpu_start = time.perf_counter(), time.process_time()
    for i, frame in enumerate(frames):  # the clock runs while frames are read too
        T = tracker.step(frame.depth_m, first=(i == 0)).T_camera_object
        cloud, _, _ = depth_to_cloud(frame.depth_m, K, 1.0, stride=cloud_stride)
        hands = hand_points_of(frame, K)
        labels = label_frame(model, T, cloud, frame.gravity, hands, params, surface)
        run.log.add(frame.t_s, labels.types)
        run.poses.append(T)
        run.hands.append(hands if hands is not None else np.zeros((0, 3)))
        if progress is not None:
            progress(i)
    run.seconds, run.cpu_seconds = time.perf_counter() - start, time.process_time() - cpu_start
    if not run.poses:
        raise PerceptionError("the sequence holds no frames; nothing to log")
    return run
