"""Phase 5's section of the configuration (calibration/, docs/calibration.md) and the
calibration file the config references.

The in situ method's acceptance, outlier and refinement constants, the ChArUco board
of the grid baseline, and the simulated robots' kinematic noise (a property of the
simulated cell, kept here with the calibration that it exists to exercise).
Units SI: metres, radians unless a field name says degrees.
"""

from pathlib import Path
from typing import Annotated

import yaml
from pydantic import Field, PositiveFloat

from config.base import Section
from core.errors import ConfigError

NonNegative = Annotated[float, Field(ge=0)]


class KinematicNoise(Section):
    """Noise on the poses a simulated arm reports (not on where it really is): one
    isotropic Gaussian draw per reading, sigma per axis (m) and rotation angle sigma (rad)."""

    position_m: NonNegative = 0.0
    rotation_rad: NonNegative = 0.0


class CharucoBoardConfig(Section):
    """The grid baseline's ChArUco board (OpenCV aruco dictionary name) and the colour
    camera that sees it (the Azure Kinect's 720p colour stream)."""

    squares_x: Annotated[int, Field(ge=3)] = 5
    squares_y: Annotated[int, Field(ge=3)] = 7
    square_m: PositiveFloat = 0.035
    marker_m: PositiveFloat = 0.026
    dictionary: str = "DICT_5X5_100"
    # Where the board lies on the table (world, m; its centre): the grid views look there.
    centre_xy: Annotated[list[float], Field(min_length=2, max_length=2)] = [0.0, 0.33]
    view_radii_m: list[PositiveFloat] = [0.35, 0.45, 0.55]  # camera to board centre
    colour_width: Annotated[int, Field(ge=64)] = 1280
    colour_height: Annotated[int, Field(ge=64)] = 720
    colour_fx: PositiveFloat = 605.0
    colour_fy: PositiveFloat = 605.0
    supersample: Annotated[int, Field(ge=1, le=4)] = 2  # rendered at n x n rays per pixel, averaged
    pixel_noise: NonNegative = 2.0  # Gaussian grey-level noise (of 255) on the rendered image
    min_corners: Annotated[int, Field(ge=4)] = 8  # fewer detected corners: the view is dropped


class CalibrationConfig(Section):
    """In situ visuo-tactile hand-eye calibration (phase 5) and its grid baseline."""

    # Where the technician put the object, roughly (world, m): the survey view looks there.
    object_hint_xyz: Annotated[list[float], Field(min_length=3, max_length=3)] = [0.0, 0.0, 0.08]
    survey_radius_m: PositiveFloat = 0.15  # survey points farther from the hint (xy) are not the object
    views: Annotated[int, Field(ge=1)] = 5
    # Views at several distances and aimed off the object: from views that all look straight at
    # it from one distance, turning the camera about the point it looks at is nearly invisible.
    view_radii_m: list[PositiveFloat] = [0.42, 0.55, 0.68]
    view_aim_offset_m: NonNegative = 0.12
    touches: Annotated[int, Field(ge=1)] = 30
    # Spacing of the calibration's touch lines (m): finer than exploration's 3 cm grid, since only
    # lines whose pad meets the seen object first are kept (a box of 10 cm left 8 at 3 cm).
    touch_grid_m: PositiveFloat = 0.01
    # The guarded part of a calibration touch (m/s): a finger face flat on the clamped object reads
    # ~130 N per mm, so at exploration's 0.1 m/s (0.2 mm a 500 Hz period) the 50 N stop came two
    # periods after the first felt contact; at 2 cm/s a period adds ~5 N.
    touch_speed_m_s: PositiveFloat = 0.02
    # The guarded part starts this far (m) before where the seen object predicts the pad meets it,
    # beyond how far the seen object may be off (``touches.COARSE``/``FINE``).
    touch_approach_m: PositiveFloat = 0.01
    min_views: Annotated[int, Field(ge=1)] = 3  # fewer usable views: no leave-one-out, refuse
    min_contacts: Annotated[int, Field(ge=6)] = 40  # tactile points needed for a 6-DoF fit
    # The survey's returns must cover this share of the object's seen top, or it is transparent or
    # shiny and the calibration refuses it before touching (opaque 0.76-0.89, glass 0.38 in the sim).
    min_top_cover: Annotated[float, Field(ge=0, le=1)] = 0.5
    view_points: Annotated[int, Field(ge=100)] = 1500  # visual points per view given to S-TIQF
    # The object's region for touch planning is the first view's cloud, through the current
    # extrinsic, grown by this much: the largest extrinsic error the method is meant to absorb.
    region_margin_m: NonNegative = 0.05
    table_clearance_m: NonNegative = 0.006  # visual points this close to the table top are the table
    # The robust mean of the per-view estimates drops those farther than k robust sigmas (MAD)
    # and the floor: one view's rotation is loose on a partial, rounded view (about 1 deg), which
    # the flange's lever (~0.6 m from the world origin) turns into centimetres of translation.
    outlier_k: PositiveFloat = 3.0
    outlier_floor_m: PositiveFloat = 0.02
    outlier_floor_deg: PositiveFloat = 2.0
    # After the joint fit a view is an outlier when its RMS point-to-surface residual exceeds
    # k times the views' median and the floor (depth noise alone gives ~0.5-1 mm).
    residual_k: PositiveFloat = 2.5
    residual_floor_m: PositiveFloat = 0.0015
    # ... or when fewer tactile points than this share of the views' median lie on its surface.
    outlier_match_share: Annotated[float, Field(ge=0, le=1)] = 0.4
    # A registration moving the camera farther did not converge; the per-view search covers this
    # much (translation plus the rotation times the viewing distance).
    max_correction_m: PositiveFloat = 0.03
    max_correction_deg: PositiveFloat = 6.0
    # Joint refinement: point-to-plane Gauss-Newton of every view's surface against the taxels.
    refine_iterations: Annotated[int, Field(ge=1)] = 30
    refine_gate_m: PositiveFloat = 0.004  # taxel points farther from a view's surface are not on it
    # The joint fit starts with looser gates (m), so that it can pull in from centimetres away.
    refine_gate_schedule_m: list[PositiveFloat] = [0.03, 0.015, 0.008]
    refine_normal_k: Annotated[int, Field(ge=6)] = 30  # neighbours of a visual point's local quadric
    # The taxel skin's stiffness: a contact point sits force / stiffness inside the object.
    contact_stiffness_n_per_m: PositiveFloat = 2000.0
    # Acceptance: a result whose leave-one-out spread exceeds either is worse, never written.
    accept_loo_m: PositiveFloat = 0.002
    accept_loo_deg: PositiveFloat = 0.2
    # The calibration file (YAML with T_flange_camera: {xyz, rpy}); relative to the config
    # file's folder. When it exists, it overrides panda.T_flange_camera at load time.
    extrinsic_file: str = ""
    board: CharucoBoardConfig = CharucoBoardConfig()


def read_extrinsic_file(path: Path) -> dict:
    """The ``{xyz, rpy}`` mapping of a calibration file; ConfigError naming what is wrong."""
    try:
        data = yaml.safe_load(Path(path).read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise ConfigError(f"calibration.extrinsic_file {path}: cannot read it ({exc}); "
                          "fix the file or clear calibration.extrinsic_file") from exc
    pose = data.get("T_flange_camera") if isinstance(data, dict) else None
    if not isinstance(pose, dict) or set(pose) != {"xyz", "rpy"}:
        raise ConfigError(f"calibration.extrinsic_file {path}: expected 'T_flange_camera: {{xyz: [..], rpy: [..]}}', "
                          f"got {pose!r}; rerun `cell calibrate` or restore a previous file")
    return pose


def apply_extrinsic_file(config, config_dir: Path):
    """The config with ``panda.T_flange_camera`` taken from the calibration file, when one is named and exists."""
    name = config.calibration.extrinsic_file
    if not name:
        return config
    path = Path(name) if Path(name).is_absolute() else Path(config_dir) / name
    if not path.exists():
        return config  # not calibrated yet: the nominal mount stands
    pose = read_extrinsic_file(path)
    return config.model_copy(update={"panda": config.panda.model_copy(
        update={"T_flange_camera": type(config.panda.T_flange_camera)(**pose)})})
