"""Touch candidates: pads on the approach lines, never through another object; reachable views."""

import numpy as np
import pytest

from config.hand_geometry import T_gripper_finger, finger_box
from core.transforms import apply
from planning.kinematics import load_panda, load_ur5
from planning.touches import pad_specs, touch_candidates
from planning.views import hemisphere_samples, view_candidates

LO, HI = np.array([-0.06, -0.06, 0.0]), np.array([0.06, 0.06, 0.16])
CLEARANCE = 0.004


@pytest.fixture(scope="module")
def setup(sim_config):
    cfg = sim_config
    lim = cfg.ur5.joint_limits
    model = load_ur5(q_min=lim.q_min, q_max=lim.q_max, dq_max=lim.dq_max)
    pads = pad_specs(cfg.gripper, cfg.tactile, 0.0, 0.005)
    return cfg, model, pads


def _candidates(setup, obstacle):
    cfg, model, pads = setup
    from sim_fakes.world import UR5_HOME
    return touch_candidates(LO, HI, pads, gripper=cfg.gripper, opening_m=0.0, model=model,
                            T_world_base=cfg.geometry.T_world_ur5_base.matrix(),
                            T_tool0_gripper=cfg.ur5.T_tool0_gripper.matrix(), q_seed=UR5_HOME,
                            obstacle_points=obstacle, clearance_m=CLEARANCE, grid_m=0.03, standoff_m=0.02)


def _wall(x0: float) -> np.ndarray:
    """A dense wall of points: another object standing at x = x0 beside the region."""
    y, z = np.meshgrid(np.linspace(-0.15, 0.15, 61), np.linspace(0.0, 0.3, 61))
    return np.column_stack([np.full(y.size, x0), y.ravel(), z.ravel()])


def _finger_volume(cfg) -> list[np.ndarray]:
    """Points filling each finger body (finger frames at the closed opening, in the gripper frame)."""
    half, centre = finger_box(cfg.gripper)
    g = np.stack(np.meshgrid(*[np.linspace(-1, 1, 5)] * 3, indexing="ij"), -1).reshape(-1, 3) * half + centre
    return [apply(T_gripper_finger(cfg.gripper, f, 0.0), g) for f in ("left", "right")]


def test_touch_candidates_never_cross_another_object(setup):
    cfg = setup[0]
    free = _candidates(setup, np.zeros((0, 3)))
    wall = _wall(0.1)
    kept = _candidates(setup, wall)
    assert len(free) > len(kept) > 0  # the wall removes some lines, not all
    fingers = np.vstack(_finger_volume(cfg))
    from scipy.spatial import cKDTree
    tree = cKDTree(wall)
    for c in kept:
        for s in np.linspace(0.0, c.max_travel_m, 30):
            T = c.T_world_gripper_start.copy()
            T[:3, 3] += c.direction * s
            assert tree.query(apply(T, fingers))[0].min() > CLEARANCE * 0.5, (c.sensor, c.pad, c.start)
    # A line whose fingers would sweep through the wall's x is gone.
    assert not any(c.kind == "side" and c.direction[0] < -0.5 for c in kept)


def test_pads_face_along_their_approach(setup):
    cfg, _, pads = setup
    for c in _candidates(setup, np.zeros((0, 3)))[:40]:
        pad = next(p for p in pads if (p.sensor, p.pad) == (c.sensor, c.pad))
        normal = c.T_world_gripper_start[:3, :3] @ pad.normal
        np.testing.assert_allclose(normal, c.direction, atol=1e-9)
        np.testing.assert_allclose(c.pad_points.mean(axis=0), c.start, atol=0.004)
        assert {c.kind for c in [c]} <= {"side", "top"} and (c.kind == "top") == (pad.face == "tip")


def test_view_samples_lie_on_the_hemisphere_and_are_reachable(sim_config):
    centre = np.array([0.0, 0.0, 0.1])
    eyes, az, el = hemisphere_samples(centre, 0.55, 200, np.random.default_rng(0), (25.0, 80.0))
    np.testing.assert_allclose(np.linalg.norm(eyes - centre, axis=1), 0.55)
    assert np.degrees(el).min() >= 25 and np.degrees(el).max() <= 80
    lim = sim_config.panda.joint_limits
    model = load_panda(q_min=lim.q_min, q_max=lim.q_max, dq_max=lim.dq_max)
    T_wb, T_fc = sim_config.geometry.T_world_panda_base.matrix(), sim_config.panda.T_flange_camera.matrix()
    from sim_fakes.world import PANDA_HOME
    views = view_candidates(centre, radius_m=0.55, n=40, rng=np.random.default_rng(1), model=model, T_world_base=T_wb,
                            T_flange_camera=T_fc, q_seed=PANDA_HOME)
    assert 0 < len(views) < 40  # the far side of the table is out of the Panda's reach
    for v in views:
        T = T_wb @ model.fk(v.q) @ T_fc
        np.testing.assert_allclose(T[:3, 3], v.T_world_camera[:3, 3], atol=1e-3)
        ahead = v.T_world_camera[:3, 2]
        assert ahead @ (centre - v.T_world_camera[:3, 3]) / 0.55 > 0.999


def test_the_pose_above_a_line_hangs_the_fingers_over_the_region(setup):
    """The arm reaches the pose above in joint space, unchecked against the objects: from beside
    the target at mid height that swing tipped it; from over the region's top it cannot."""
    cfg, model, _ = setup
    fingers = np.vstack(_finger_volume(cfg))
    T_world_base, T_tool0_gripper = cfg.geometry.T_world_ur5_base.matrix(), cfg.ur5.T_tool0_gripper.matrix()
    for c in _candidates(setup, np.zeros((0, 3))):
        T_world_gripper = T_world_base @ model.fk(c.q_above) @ T_tool0_gripper
        assert apply(T_world_gripper, fingers)[:, 2].min() > HI[2], (c.kind, c.start)


class _Grid:
    """The one grid query ``bare_first`` makes: distance to the first cell at or above ``p_min``,
    here a slab of occupied space (x >= x_wall) only below ``z_top``."""

    voxel = 0.005

    def __init__(self, x_wall, z_top):
        self.x_wall, self.z_top = x_wall, z_top

    def distance_to(self, origins, direction, max_m, p_min, p_flat=None):
        d = (self.x_wall - origins[:, 0]) / direction[0]
        return np.where((origins[:, 2] <= self.z_top) & (d >= 0) & (d <= max_m), d, np.inf)


def test_a_touch_whose_bare_finger_end_meets_known_surface_first_is_flagged(setup):
    from planning.touches import bare_first

    side = [c for c in _candidates(setup, np.zeros((0, 3))) if c.kind == "side" and c.direction[0] > 0.99]
    assert side
    c = side[0]
    pad_bottom = c.pad_points[:, 2].min()
    assert c.bare_points[:, 2].min() < pad_bottom - 0.01  # the finger hangs below its pad
    # A wider body below the pad (a bottle's shoulder above it): the bare end meets it, the pad does not.
    assert bare_first(_Grid(-0.03, pad_bottom - 0.005), c)
    # Known surface at the pad's height as well: the pad meets it as early, a real touch.
    assert not bare_first(_Grid(-0.03, c.pad_points[:, 2].max()), c)


def _box_solid(centre_xy, size_xy, yaw_rad, top_z, pitch=0.002) -> np.ndarray:
    """Points filling the walls and top of a box standing on the table (world, m)."""
    c, s = np.cos(yaw_rad), np.sin(yaw_rad)
    u, v = np.meshgrid(np.arange(-size_xy[0] / 2, size_xy[0] / 2 + 1e-9, pitch),
                       np.arange(-size_xy[1] / 2, size_xy[1] / 2 + 1e-9, pitch))
    xy = np.column_stack([u.ravel(), v.ravel()]) @ np.array([[c, s], [-s, c]]) + centre_xy
    levels = np.arange(0.0, top_z + 1e-9, pitch)
    return np.column_stack([np.repeat(xy, len(levels), axis=0), np.tile(levels, len(xy))])


def test_first_meetings_of_a_face_on_wall_are_at_once_and_a_corner_beside_the_pad_meets_bare_first(setup):
    from planning.touches import first_meetings

    side = [c for c in _candidates(setup, np.zeros((0, 3))) if c.kind == "side" and c.direction[0] > 0.99]
    c = side[0]
    top = float(c.start[2] + 0.012)  # the pad centre 12 mm under the top edge
    face_x = float(c.pad_points[:, 0].max())  # where the pad's face stands at the line's start (x)
    # A wall square to the line, 5 cm ahead: pad and bare face meet it together, 5 cm on.
    wall = _box_solid([face_x + 0.05 + 0.03, c.start[1]], [0.06, 0.2], 0.0, top)
    pad, bare = first_meetings(c, wall, 0.005)
    assert pad == pytest.approx(0.05, abs=0.0015) and bare == pytest.approx(pad, abs=0.001)
    # A box turned 45 deg whose corner lies 14 mm to the side of the line: the finger's edge meets it.
    half = 0.03 / np.sqrt(2)  # the half diagonal of a 3 cm square: its near corner lies this far before its centre
    corner = _box_solid([face_x + 0.05 + half, c.start[1] + 0.014], [0.03, 0.03], np.pi / 4, top)
    pad, bare = first_meetings(c, corner, 0.005)
    assert bare < pad - 0.003
    # Nothing on the line: neither meets.
    assert first_meetings(c, wall + [0.0, 0.5, 0.0], 0.005) == (np.inf, np.inf)
