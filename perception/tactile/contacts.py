"""Contacting taxels as 3D contact points in the world frame."""

from dataclasses import dataclass

import numpy as np

from config.hand_geometry import T_gripper_finger, TaxelLayout
from config.schema import GripperConfig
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


def finger_pose(T_world_tool0: np.ndarray, T_tool0_gripper: np.ndarray, gripper: GripperConfig, finger: str,
                opening_m: float) -> np.ndarray:
    """T_world_finger from the UR5 flange pose, the gripper mount and the jaw opening (m).

    ``T_world_tool0`` is ``T_world_ur5_base @ T_base_tool0`` at the sample time. The
    opening is clipped into the stroke: the gripper's position is quantised
    (1/255 of the stroke) and may read a hair outside it.
    """
    opening = float(np.clip(opening_m, 0.0, gripper.stroke_m))
    return T_world_tool0 @ T_tool0_gripper @ T_gripper_finger(gripper, finger, opening)


def world_contacts(forces: np.ndarray, normalised: np.ndarray, layout: TaxelLayout, *, T_world_tool0: np.ndarray,
                   T_tool0_gripper: np.ndarray, gripper: GripperConfig, opening_m: float, tau_f: float = 1.1,
                   t_ns: int = 0) -> Contacts:
    """Contacting taxels of one frame as world-frame points, normals, forces, taxel indices and time."""
    T_world_finger = finger_pose(T_world_tool0, T_tool0_gripper, gripper, layout.finger, opening_m)
    return taxel_contacts(forces, normalised, layout, T_world_finger, tau_f=tau_f, t_ns=t_ns)
