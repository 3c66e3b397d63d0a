"""Surface samples of the simulated arms' bodies: URDF links, gripper, fingers, camera.

Contact with the world is judged on these points (their signed distance into the
world's objects), so every link and tool body can touch something. Links come from
the shipped URDFs' collision primitives (cylinders, boxes, spheres), the gripper
housing, fingers and camera body from the config's geometry. Points are in the
owning frame: the URDF link frame, or the tool frame (``tool0`` / ``panda_flange``).
"""

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from core.transforms import apply, from_xyz_rpy, make_T

URDF_DIR = Path(__file__).resolve().parents[2] / "planning" / "urdf"
SPACING_M = 0.015  # sample spacing on link surfaces: finer than the smallest object the links can meet
# 2F-140 chassis (m), from the flange down 10 cm; across the jaw axis (y) no wider than the closed
# fingers' backs (a simplification of the linkage, which folds in as the jaws close).
GRIPPER_HOUSING_HALF = np.array([0.035, 0.014, 0.05])
CAMERA_BODY_HALF = np.array([0.052, 0.02, 0.026])  # Azure Kinect head (m) around the optical frame


@dataclass(frozen=True)
class Body:
    """One rigid body of an arm: surface points in ``frame`` (a link or the tool frame)."""

    name: str
    frame: str
    points: np.ndarray  # (N,3) m


def box_surface(half: np.ndarray, spacing: float) -> np.ndarray:
    """Points on the six faces of an axis-aligned box centred at the origin (m)."""
    half = np.asarray(half, float)
    n = np.maximum(2, np.ceil(2 * half / spacing).astype(int) + 1)
    axes = [np.linspace(-h, h, k) for h, k in zip(half, n)]
    faces = []
    for a in range(3):
        b, c = [i for i in range(3) if i != a]
        gb, gc = np.meshgrid(axes[b], axes[c], indexing="ij")
        for sign in (-1, 1):
            face = np.zeros((gb.size, 3))
            face[:, a], face[:, b], face[:, c] = sign * half[a], gb.ravel(), gc.ravel()
            faces.append(face)
    return np.unique(np.vstack(faces).round(9), axis=0)


def cylinder_surface(radius: float, length: float, spacing: float) -> np.ndarray:
    """Points on a z-axis cylinder centred at the origin: side and both caps (m)."""
    k = max(8, int(np.ceil(2 * np.pi * radius / spacing)))
    phi = np.linspace(0, 2 * np.pi, k, endpoint=False)
    z = np.linspace(-length / 2, length / 2, max(2, int(np.ceil(length / spacing)) + 1))
    pz, pp = np.meshgrid(z, phi, indexing="ij")
    side = np.column_stack([radius * np.cos(pp.ravel()), radius * np.sin(pp.ravel()), pz.ravel()])
    caps = []
    for r in np.arange(0.0, radius, spacing):
        m = max(1, int(np.ceil(2 * np.pi * r / spacing)))
        a = np.linspace(0, 2 * np.pi, m, endpoint=False)
        ring = np.column_stack([r * np.cos(a), r * np.sin(a), np.zeros(m)])
        caps += [ring + [0, 0, length / 2], ring - [0, 0, length / 2]]
    return np.vstack([side, *caps])


def sphere_surface(radius: float, spacing: float) -> np.ndarray:
    n = max(20, int(4 * np.pi * radius ** 2 / spacing ** 2))
    i = np.arange(n) + 0.5
    phi, theta = np.arccos(1 - 2 * i / n), np.pi * (1 + 5 ** 0.5) * i
    return radius * np.column_stack([np.cos(theta) * np.sin(phi), np.sin(theta) * np.sin(phi), np.cos(phi)])


def _primitive(geometry: ET.Element, spacing: float) -> np.ndarray:
    shape = geometry[0]
    if shape.tag == "cylinder":
        return cylinder_surface(float(shape.get("radius")), float(shape.get("length")), spacing)
    if shape.tag == "box":
        return box_surface(np.array(shape.get("size").split(), float) / 2, spacing)
    if shape.tag == "sphere":
        return sphere_surface(float(shape.get("radius")), spacing)
    raise ValueError(f"URDF collision shape {shape.tag!r} is not a primitive the simulation samples")


@lru_cache(maxsize=4)
def link_bodies(urdf_name: str, base_link: str, spacing: float = SPACING_M) -> tuple[Body, ...]:
    """One body per moving URDF link with collision shapes (the base link stands on the table by design)."""
    root = ET.parse(URDF_DIR / urdf_name).getroot()
    bodies = []
    for link in root.iter("link"):
        name = link.get("name")
        if name == base_link:
            continue
        parts = []
        for col in link.iter("collision"):
            origin = col.find("origin")
            xyz = np.array((origin.get("xyz") if origin is not None else "0 0 0").split(), float)
            rpy = np.array((origin.get("rpy", "0 0 0") if origin is not None else "0 0 0").split(), float)
            parts.append(apply(from_xyz_rpy(xyz, rpy), _primitive(col.find("geometry"), spacing)))
        if parts:
            bodies.append(Body(name, name, np.vstack(parts)))
    return tuple(bodies)


def tool_box(name: str, half: np.ndarray, T_tool_box: np.ndarray, spacing: float) -> Body:
    """A box rigid with the tool frame."""
    return Body(name, "tool", apply(T_tool_box, box_surface(half, spacing)))


def gripper_housing(T_tool0_gripper: np.ndarray, spacing: float = 0.01) -> Body:
    return tool_box("gripper", GRIPPER_HOUSING_HALF, T_tool0_gripper @ make_T(None, [0, 0, 0.05]), spacing)


def camera_body(T_flange_camera: np.ndarray, spacing: float = 0.01) -> Body:
    return tool_box("camera", CAMERA_BODY_HALF, T_flange_camera @ make_T(None, [0, 0, -0.02]), spacing)
