"""Geometry the gripper and tactile sections describe: finger poses and taxels.

Frames (see DESIGN.md): ``ur5_tool0`` is the UR5 flange; the gripper frame
``T_tool0_gripper`` sits on it with +z along the fingers. Each finger frame has
its origin at the centre of the finger's inner (gripping) face, +z towards the
fingertip and +y out of the inner face towards the other finger. The 2F-140's
linkage is modelled as parallel jaws: the fingers translate along the gripper's
y axis, the left finger at +opening/2 and the right one at -opening/2.

Both the simulated fingers and the contact perception use this one module, so
the taxel a driver reports and the taxel the simulation pressed are the same.
"""

from dataclasses import dataclass

import numpy as np

from config.schema import FingerGeometry, GripperConfig, PadLayout, TactileSensorConfig
from core.transforms import make_T

# Fixed rotation of the left finger frame: pi about z so that its +y faces -y (inwards).
_R_LEFT = np.diag([-1.0, -1.0, 1.0])


@dataclass(frozen=True)
class TaxelLayout:
    """Taxel positions and outward normals of one sensor, in its finger frame (m)."""

    sensor: str
    finger: str
    positions: np.ndarray  # (N,3) on the pad surface
    normals: np.ndarray  # (N,3) unit, pointing out of the finger
    pad_names: tuple[str, ...]
    pad_index: np.ndarray  # (N,) index into pad_names
    grid_index: np.ndarray  # (N,2) row, col within its pad

    @property
    def count(self) -> int:
        return len(self.positions)

    def pad_taxels(self, pad: str) -> np.ndarray:
        """Indices of the taxels of one pad."""
        return np.flatnonzero(self.pad_index == self.pad_names.index(pad))


def _pad_grid(pad: PadLayout) -> tuple[np.ndarray, np.ndarray]:
    """Row and column offsets (m) of a pad's taxel centres from the pad centre."""
    rows = (np.arange(pad.rows) - (pad.rows - 1) / 2) * pad.pitch_m + pad.centre_offset_m[0]
    cols = (np.arange(pad.cols) - (pad.cols - 1) / 2) * pad.pitch_m + pad.centre_offset_m[1]
    r, c = np.meshgrid(rows, cols, indexing="ij")
    return r.ravel(), c.ravel()


def pad_taxels(pad: PadLayout, finger: FingerGeometry) -> tuple[np.ndarray, np.ndarray]:
    """Positions and normals (finger frame) of one pad's taxels, row-major."""
    r, c = _pad_grid(pad)
    n = len(r)
    if pad.face == "inner":
        pos = np.column_stack([c, np.zeros(n), r])
        normal = [0.0, 1.0, 0.0]
    elif pad.face == "outer":
        pos = np.column_stack([c, np.full(n, -finger.thickness), r])
        normal = [0.0, -1.0, 0.0]
    else:  # tip: rows along the finger's width (x), cols across its thickness (y)
        pos = np.column_stack([r, -finger.thickness / 2 + c, np.full(n, finger.length / 2)])
        normal = [0.0, 0.0, 1.0]
    return pos, np.tile(normal, (n, 1))


def taxel_layout(sensor: TactileSensorConfig, finger: FingerGeometry) -> TaxelLayout:
    """All taxels of one sensor, pads in config order, each pad row-major."""
    positions, normals, pad_index, grid = [], [], [], []
    for k, pad in enumerate(sensor.pads):
        pos, nrm = pad_taxels(pad, finger)
        positions.append(pos)
        normals.append(nrm)
        pad_index.append(np.full(len(pos), k))
        rr, cc = np.meshgrid(np.arange(pad.rows), np.arange(pad.cols), indexing="ij")
        grid.append(np.column_stack([rr.ravel(), cc.ravel()]))
    return TaxelLayout(
        sensor=sensor.name,
        finger=sensor.finger,
        positions=np.vstack(positions),
        normals=np.vstack(normals),
        pad_names=tuple(p.name for p in sensor.pads),
        pad_index=np.concatenate(pad_index),
        grid_index=np.vstack(grid),
    )


def T_gripper_finger(gripper: GripperConfig, finger: str, opening_m: float) -> np.ndarray:
    """Pose of a finger frame in the gripper frame for a jaw opening (m)."""
    if not 0.0 <= opening_m <= gripper.stroke_m + 1e-9:
        raise ValueError(f"opening_m={opening_m} outside the stroke [0, {gripper.stroke_m}] m")
    z = gripper.finger_root_z_m + gripper.finger.length / 2
    if finger == "left":
        return make_T(_R_LEFT, [0.0, opening_m / 2, z])
    if finger == "right":
        return make_T(np.eye(3), [0.0, -opening_m / 2, z])
    raise ValueError(f"finger={finger!r}; expected 'left' or 'right'")


def finger_box(gripper: GripperConfig) -> tuple[np.ndarray, np.ndarray]:
    """Half extents and centre (finger frame, m) of the finger body box."""
    f = gripper.finger
    return np.array([f.width / 2, f.thickness / 2, f.length / 2]), np.array([0.0, -f.thickness / 2, 0.0])
