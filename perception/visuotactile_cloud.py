"""The target's sparse visuo-tactile cloud: camera points of its segment and contact points with normals.

World frame, metres. Each point carries its source (``SOURCES``) and the index of
the exploration action that produced it, so later phases can weigh them apart and
a benchmark can replay the cloud as it grew.
"""

from dataclasses import dataclass, field

import numpy as np

SOURCES = ("camera", "touch")


@dataclass
class VisuoTactileCloud:
    """Points (N,3), outward surface normals (N,3; zero where unknown, as for camera points),
    the source index of each point into ``SOURCES`` and the action step that produced it."""

    points: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    normals: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    source: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int8))
    step: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int32))

    def __len__(self) -> int:
        return len(self.points)

    def add(self, points: np.ndarray, source: str, step: int, normals: np.ndarray | None = None) -> None:
        points = np.asarray(points, float).reshape(-1, 3)
        normals = np.zeros_like(points) if normals is None else np.asarray(normals, float).reshape(-1, 3)
        self.points = np.vstack([self.points, points])
        self.normals = np.vstack([self.normals, normals])
        self.source = np.concatenate([self.source, np.full(len(points), SOURCES.index(source), np.int8)])
        self.step = np.concatenate([self.step, np.full(len(points), step, np.int32)])

    def up_to(self, step: int) -> np.ndarray:
        """Points observed by actions 0..step."""
        return self.points[self.step <= step]

    def of(self, source: str) -> np.ndarray:
        return self.points[self.source == SOURCES.index(source)]
