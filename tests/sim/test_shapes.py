"""Procedural shapes: every part closed and outward, sizes realistic, SDF usable."""

import numpy as np
import open3d as o3d
import pytest

from core.errors import SceneError
from sim_fakes.world import (
    CATEGORIES,
    CATEGORY_PARAMS,
    CLUTTER_KINDS,
    CLUTTER_PARAMS,
    make_shape,
    part_to_open3d,
    part_volume,
    sample_surface,
    shape_volume,
    signed_distance,
)

ALL_KINDS = CATEGORIES + CLUTTER_KINDS
TABLES = {**CATEGORY_PARAMS, **CLUTTER_PARAMS}
SEEDS = (0, 1, 2)

# kind -> (height range, largest half-extent in x or y range), metres, unscaled.
HOUSEHOLD_SIZES = {
    "bottle": ((0.18, 0.30), (0.03, 0.045)),
    "cup": ((0.08, 0.11), (0.035, 0.045)),
    "mug": ((0.08, 0.11), (0.06, 0.085)),  # handle side
    "wine_glass": ((0.11, 0.22), (0.03, 0.05)),
    "spray_bottle": ((0.18, 0.30), (0.03, 0.075)),
    "detergent_bottle": ((0.21, 0.31), (0.08, 0.13)),  # handle side
}


def shape(kind, seed=0, **kw):
    return make_shape(kind, np.random.default_rng(seed), **kw)


def assert_closed_outward(part):
    mesh = o3d.geometry.TriangleMesh(o3d.utility.Vector3dVector(part.vertices),
                                     o3d.utility.Vector3iVector(part.triangles))
    assert mesh.is_watertight(), part.name  # edge- and vertex-manifold, no self-intersection
    assert mesh.is_orientable(), part.name
    assert not mesh.is_self_intersecting(), part.name
    assert part_volume(part) > 0, f"{part.name} faces inward"
    assert np.unique(part.triangles).size == len(part.vertices), f"{part.name} unused vertices"


def assert_valid(s):
    assert s.parts and s.triangle_count() < 6000
    for part in s.parts:
        assert part.vertices.dtype == np.float64 and part.triangles.dtype == np.int32
        assert_closed_outward(part)
    lo, _ = s.bounds()
    assert abs(lo[2]) < 1e-9, "the resting face must be z = 0"


@pytest.mark.parametrize("kind", ALL_KINDS)
@pytest.mark.parametrize("seed", SEEDS)
def test_every_part_is_closed_and_outward(kind, seed):
    assert_valid(shape(kind, seed))


@pytest.mark.parametrize("kind", ALL_KINDS)
def test_parameter_range_corners_stay_valid(kind):
    """All-low, all-high and mixed corners of the documented draw ranges."""
    table = TABLES[kind]
    rng = np.random.default_rng(7)
    corners = [np.zeros(len(table), int), np.ones(len(table), int),
               *(rng.integers(0, 2, len(table)) for _ in range(3))]
    for corner in corners:
        overrides = {name: spec[i] for (name, spec), i in zip(table.items(), corner)}
        assert_valid(shape(kind, scale_range=None, **overrides))


@pytest.mark.parametrize("kind", CATEGORIES)
def test_categories_have_household_sizes(kind):
    (h_lo, h_hi), (w_lo, w_hi) = HOUSEHOLD_SIZES[kind]
    for seed in range(5):
        lo, hi = shape(kind, seed, scale_range=None).bounds()
        assert h_lo <= hi[2] <= h_hi
        assert w_lo <= np.abs(np.r_[lo[:2], hi[:2]]).max() <= w_hi


@pytest.mark.parametrize("kind", CLUTTER_KINDS)
def test_clutter_has_tabletop_sizes(kind):
    lo, hi = shape(kind, 3, scale_range=None).bounds()
    assert np.all(hi - lo > 0.005) and np.all(hi - lo < 0.3)


@pytest.mark.parametrize("kind", ("mug", "detergent_bottle", "spray_bottle"))
def test_handle_and_trigger_point_along_plus_x(kind):
    lo, hi = shape(kind, 4, scale_range=None).bounds()
    assert hi[0] > -lo[0] + 0.01


@pytest.mark.parametrize("kind", ALL_KINDS)
def test_same_seed_gives_identical_shape(kind):
    a, b, c = shape(kind, 11), shape(kind, 11), shape(kind, 12)
    assert a.params == b.params and np.array_equal(a.scale, b.scale)
    for pa, pb in zip(a.parts, b.parts):
        assert np.array_equal(pa.vertices, pb.vertices)
        assert np.array_equal(pa.triangles, pb.triangles)
    assert a.params != c.params


@pytest.mark.parametrize("kind", ("mug", "spray_bottle", "box"))
def test_scale_is_applied_per_axis(kind):
    plain, scaled = shape(kind, 5, scale_range=None), shape(kind, 5)
    assert np.array_equal(plain.scale, np.ones(3))
    assert np.all((scaled.scale >= 0.85) & (scaled.scale <= 1.15))
    assert np.ptp(scaled.scale) > 1e-3, "the three axes get their own factors"
    (lo0, hi0), (lo1, hi1) = plain.bounds(), scaled.bounds()
    np.testing.assert_allclose(hi1 / hi0, scaled.scale, rtol=1e-12)
    np.testing.assert_allclose(lo1[:2] / lo0[:2], scaled.scale[:2], rtol=1e-12)
    for canon, p in zip(scaled.canonical_parts(), plain.parts):
        np.testing.assert_allclose(canon.vertices, p.vertices, atol=1e-12)


def test_override_replaces_only_that_parameter():
    a = shape("bottle", 3)
    b = shape("bottle", 3, height=0.25)
    assert b.params["height"] == 0.25 and b.bounds()[1][2] == pytest.approx(0.25 * b.scale[2])
    assert {k: v for k, v in a.params.items() if k != "height"} == \
           {k: v for k, v in b.params.items() if k != "height"}
    table = shape("box", 0, scale_range=None, size_x=1.2, size_y=0.8, size_z=0.03)
    np.testing.assert_allclose(table.bounds()[1] - table.bounds()[0], [1.2, 0.8, 0.03])


def test_errors_name_the_problem():
    with pytest.raises(SceneError, match="'teapot'.*bottle.*flat_box"):
        shape("teapot")
    with pytest.raises(SceneError, match="no parameter 'colour'.*height"):
        shape("cup", colour=1.0)
    with pytest.raises(SceneError, match="'height' = 0.5 is outside"):
        shape("cup", height=0.5)
    with pytest.raises(SceneError, match="must be a number"):
        shape("cup", height="tall")
    with pytest.raises(SceneError, match="scale_range"):
        shape("cup", scale_range=(1.2, 0.8))


@pytest.mark.parametrize("kind", ("cup", "mug", "wine_glass"))
def test_vessels_are_hollow_with_open_tops(kind):
    s = shape(kind, 6, scale_range=None)
    top = s.bounds()[1][2]
    # straight down the axis, from above the rim into the cavity: never solid
    z_start = s.params["floor"] + 0.002 if "floor" in s.params else top - 0.04
    axis = np.column_stack([np.zeros(40), np.zeros(40), np.linspace(z_start, top + 0.01, 40)])
    assert np.all(signed_distance(s.parts, axis) > 0)


@pytest.mark.parametrize("kind", ("cup", "mug"))
def test_cup_wall_is_solid_and_cavity_empty(kind):
    s = shape(kind, 8)
    p = s.params
    h, r_top, wall = p["height"], p["top_radius"], p["wall"]
    z = h / 2
    r_out = p["bottom_ratio"] * r_top + (1 - p["bottom_ratio"]) * r_top * z / (h - wall / 2)
    in_wall = np.array([[r_out - wall / 2, 0, z], [0, -(r_out - wall / 2), z]]) * s.scale
    in_cavity = np.array([[0, 0, z], [0.5 * r_out, 0, 0.8 * h]]) * s.scale
    assert np.all(signed_distance(s.parts, in_wall) < -0.001 * s.scale.min())
    assert np.all(signed_distance(s.parts, in_cavity) > 0.005)


def test_mug_handle_is_a_reachable_loop():
    s = shape("mug", 9)
    body, handle = s.parts
    far = handle.vertices[np.argmax(handle.vertices[:, 0])]
    in_tube = far - [s.params["handle_radius"] * s.scale[0], 0, 0]
    z_c = s.params["handle_center_ratio"] * s.params["height"] * s.scale[2]
    wall_x = body.vertices[:, 0].max()
    in_gap = np.array([(wall_x + in_tube[0]) / 2, 0, z_c])  # between the body and the grip
    assert signed_distance(s.parts, in_tube[None])[0] < -0.002
    assert signed_distance(s.parts, in_gap[None])[0] > 0.005


@pytest.mark.parametrize("kind", ("bottle", "mug", "spray_bottle", "detergent_bottle"))
def test_attached_parts_are_sunk_into_their_support(kind):
    s = shape(kind, 10)
    for part in s.parts[1:]:  # a handle sinks its vertices into the body; a neck into the head
        rest = [p for p in s.parts if p is not part]
        rest_vertices = np.vstack([p.vertices for p in rest])
        depth = min(signed_distance(rest, part.vertices).min(),
                    signed_distance((part,), rest_vertices).min())
        assert depth < -0.001, part.name


def test_mug_handle_stays_out_of_the_cavity():
    for seed in range(5):
        s = shape("mug", seed, scale_range=None)
        p = s.params
        h, r_top = p["height"], p["top_radius"]
        v = s.parts[1].vertices
        r_in = (p["bottom_ratio"] * r_top + (1 - p["bottom_ratio"]) * r_top
                * v[:, 2] / (h - p["wall"] / 2) - p["wall"])
        assert np.all(np.hypot(v[:, 0], v[:, 1]) > r_in + 1e-4)


@pytest.mark.parametrize("kind", ("mug", "spray_bottle", "detergent_bottle", "wine_glass", "can"))
def test_sample_surface_lies_on_surface_with_outward_normals(kind):
    s = shape(kind, 12)
    pts, nrm = sample_surface(s.parts, 1500, np.random.default_rng(0))
    assert pts.shape == nrm.shape == (1500, 3)
    np.testing.assert_allclose(np.linalg.norm(nrm, axis=1), 1.0, atol=1e-9)
    assert np.abs(signed_distance(s.parts, pts)).max() < 1e-4
    eps = 5e-4  # thinner than every wall, so stepping in lands in the solid
    assert np.mean(signed_distance(s.parts, pts + eps * nrm) > 0) > 0.98
    assert np.mean(signed_distance(s.parts, pts - eps * nrm) < 0) > 0.98
    again, _ = sample_surface(s.parts, 1500, np.random.default_rng(0))
    assert np.array_equal(pts, again)


def test_sample_surface_is_area_weighted():
    s = shape("box", 0, scale_range=None, size_x=0.2, size_y=0.1, size_z=0.05)
    pts, nrm = sample_surface(s.parts, 20000, np.random.default_rng(1))
    share_top = np.mean(nrm[:, 2] > 0.5)
    area = np.array([0.2 * 0.1, 0.2 * 0.05, 0.1 * 0.05])
    assert share_top == pytest.approx(area[0] / (2 * area.sum()), abs=0.01)


def test_volumes_match_closed_forms():
    box_ = shape("box", 0, scale_range=None)
    assert shape_volume(box_.parts) == pytest.approx(np.prod(box_.bounds()[1] - box_.bounds()[0]))
    ball = shape("sphere", 0, scale_range=None)
    assert shape_volume(ball.parts) == pytest.approx(4 / 3 * np.pi * ball.params["radius"] ** 3,
                                                     rel=0.01)
    cyl = shape("cylinder", 0, scale_range=None)
    r, h = cyl.params["radius"], cyl.params["height"]
    assert shape_volume(cyl.parts) == pytest.approx(np.pi * r * r * h, rel=0.01)


def test_part_to_open3d_feeds_a_raycasting_scene():
    part = shape("mug", 0).parts[0]
    mesh = part_to_open3d(part)
    assert mesh.vertex.positions.dtype == o3d.core.float32
    assert mesh.triangle.indices.dtype == o3d.core.int32
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(mesh)
    ray = o3d.core.Tensor([[0.0, 0.0, 1.0, 0.0, 0.0, -1.0]], dtype=o3d.core.float32)
    hit = scene.cast_rays(ray)["t_hit"].numpy()[0]
    assert 1.0 - part.vertices[:, 2].max() < hit < 1.0  # down the mug onto its inner floor
