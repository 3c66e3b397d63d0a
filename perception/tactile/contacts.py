"""Contacting taxels as 3D contact points in the world frame."""

from dataclasses import dataclass

import numpy as np

from config.hand_geometry import TaxelLayout
from core.transforms import apply, rotate


@dataclass(frozen=True)
class Contacts:
    """Contact points (world frame, m), outward finger normals, and where they came from."""

    points: np.ndarray  # (K,3)
    normals: np.ndarray  # (K,3) unit, out of the finger (into the touched object: -normals)
    forces_n: np.ndarray  # (K,) force magnitude
    sensor: str
    taxels: np.ndarray  # (K,) taxel index in the sensor's layout
    t_ns: int

    def __len__(self) -> int:
        return len(self.points)


def taxel_contacts(forces: np.ndarray, normalised: np.ndarray, layout: TaxelLayout, T_world_finger: np.ndarray,
                   *, tau_f: float = 1.1, t_ns: int = 0) -> Contacts:
    """Taxels at or above ``tau_f`` as world-frame contact points.

    ``T_world_finger`` is the finger frame's pose at the sample time (from the
    arm's tool pose, the gripper mount and the jaw opening).
    """
    hit = np.flatnonzero(np.asarray(normalised) >= tau_f)
    return Contacts(
        points=apply(T_world_finger, layout.positions[hit]),
        normals=rotate(T_world_finger, layout.normals[hit]),
        forces_n=np.linalg.norm(np.asarray(forces)[hit], axis=1),
        sensor=layout.sensor,
        taxels=hit,
        t_ns=t_ns,
    )
