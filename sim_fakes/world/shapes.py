"""Procedural household objects of the simulated world: targets and clutter.

Every shape is a union of :class:`Part` surfaces, each closed, watertight and
outward-oriented, so the fake camera can ray-cast them and the fake fingers can
take the signed distance of the object as the minimum over its parts.

Canonical frame of every shape (metres): origin at the centre of the resting
face, z = 0 on the table, z up along the axis of symmetry; the handle of the mug
and of the detergent bottle and the trigger and nozzle of the spray bottle point
along +x. ``CATEGORY_PARAMS`` documents the uniform draw range of every instance
parameter; ``make_shape`` draws them, builds the canonical parts and applies a
per-axis ``scale`` so that category-level variation and a 3-DoF scale ground
truth both exist.
"""

from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from core.errors import SceneError
from core.transforms import make_T
from sim_fakes.world.clutter_shapes import CLUTTER_BUILDERS, CLUTTER_PARAMS
from sim_fakes.world.mesh_builders import (Part, box, lathe, part_to_open3d, part_volume,
                                     rounded_box, rounded_polyline, sample_surface, scaled,
                                     shape_volume, signed_distance, swept_tube, transformed,
                                     vessel_profile)

__all__ = ["CATEGORIES", "CLUTTER_KINDS", "CATEGORY_PARAMS", "Part", "ShapeInstance",
           "make_shape", "part_to_open3d", "part_volume", "sample_surface", "shape_volume",
           "signed_distance"]

# category -> parameter -> (low, high) of its uniform draw; metres, radians or ratios.
CATEGORY_PARAMS: dict[str, dict[str, tuple[float, float]]] = {
    "bottle": {
        "height": (0.18, 0.30),           # total, cap included
        "radius": (0.03, 0.045),          # body
        "shoulder_ratio": (0.5, 0.65),    # shoulder start height / height
        "shoulder_fraction": (0.4, 0.7),  # share of shoulder-to-cap span that tapers
        "neck_ratio": (0.3, 0.45),        # neck radius / body radius
        "cap_height": (0.012, 0.022),
        "base_fillet": (0.003, 0.008),
    },
    "cup": {
        "height": (0.08, 0.11),
        "top_radius": (0.035, 0.045),     # outer, at the rim
        "bottom_ratio": (0.7, 0.9),       # outer base radius / top radius (taper)
        "wall": (0.003, 0.004),
        "floor": (0.004, 0.008),          # inner floor height above the table
        "base_fillet": (0.002, 0.005),
    },
    "mug": {
        "height": (0.08, 0.11),
        "top_radius": (0.037, 0.045),
        "bottom_ratio": (0.92, 1.0),
        "wall": (0.003, 0.0045),
        "floor": (0.005, 0.008),
        "base_fillet": (0.002, 0.005),
        "handle_radius": (0.0045, 0.0065),      # of the tube
        "handle_reach": (0.022, 0.032),         # tube axis distance from the wall
        "handle_span_ratio": (0.45, 0.6),       # vertical span of the tube axis / height
        "handle_center_ratio": (0.48, 0.55),    # handle centre height / height
    },
    "wine_glass": {
        "foot_radius": (0.030, 0.040),
        "foot_thickness": (0.003, 0.005),
        "foot_rise": (0.004, 0.010),      # the foot's cone up to the stem
        "stem_radius": (0.0035, 0.005),
        "stem_height": (0.05, 0.09),
        "bowl_radius": (0.035, 0.045),    # cavity ellipse, horizontal semi-axis
        "bowl_depth": (0.045, 0.065),     # cavity ellipse, vertical semi-axis
        "rim_angle": (1.75, 2.2),         # rad along the ellipse from its bottom; > pi/2 closes in
        "wall": (0.002, 0.003),           # glass is thinner than a cup
    },
    "spray_bottle": {
        "body_height": (0.13, 0.19),      # height where the shoulder starts
        "radius": (0.030, 0.040),
        "shoulder_height": (0.015, 0.03),
        "neck_radius": (0.011, 0.014),
        "neck_height": (0.012, 0.025),
        "base_fillet": (0.003, 0.006),
        "head_length": (0.055, 0.075),    # along x
        "head_width_margin": (0.003, 0.006),  # head half-width minus neck radius
        "head_height": (0.03, 0.042),
        "head_back_margin": (0.003, 0.008),   # head overhang behind the neck (-x)
        "nozzle_radius": (0.004, 0.006),
        "nozzle_length": (0.008, 0.015),
        "trigger_length": (0.025, 0.035),
        "trigger_tilt": (0.1, 0.3),       # rad, the trigger's foot swings toward +x
    },
    "detergent_bottle": {
        "length_x": (0.10, 0.15),
        "width_y": (0.06, 0.09),
        "height": (0.20, 0.28),           # body, without the cap
        "corner_radius": (0.012, 0.02),   # vertical edges
        "edge_radius": (0.006, 0.012),    # top and bottom edges
        "cap_ratio": (0.5, 0.8),          # cap radius / half-width of the flat top
        "cap_height": (0.02, 0.03),
        "handle_radius": (0.007, 0.009),
        "handle_reach": (0.025, 0.035),   # tube axis distance from the +x face
        "handle_span": (0.07, 0.11),      # vertical span of the tube axis
    },
}
CATEGORIES = tuple(CATEGORY_PARAMS)
CLUTTER_KINDS = tuple(CLUTTER_PARAMS)

EMBED = 0.003  # m that an attached part sinks into its support, so the union is closed


@dataclass(frozen=True, eq=False)
class ShapeInstance:
    """One drawn object: its category, drawn parameters, per-axis scale and parts.

    ``parts`` are in the object frame and already scaled by the (3,) per-axis
    ``scale``; ``params`` are the canonical (unscaled) values. ``eq=False``
    because the fields hold arrays.
    """

    category: str
    params: dict[str, float]
    scale: np.ndarray
    parts: tuple[Part, ...]

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(min, max) corners (m) of the scaled shape in the object frame."""
        v = np.vstack([p.vertices for p in self.parts])
        return v.min(axis=0), v.max(axis=0)

    def canonical_parts(self) -> tuple[Part, ...]:
        """The unscaled shape, the reconstruction ground truth."""
        return tuple(scaled(p, 1.0 / self.scale) for p in self.parts)

    def triangle_count(self) -> int:
        """Triangles over all parts (the camera's ray-casting load)."""
        return sum(len(p.triangles) for p in self.parts)


def make_shape(kind: str, rng: np.random.Generator, *, scale_range=(0.85, 1.15),
               **overrides) -> ShapeInstance:
    """Draw an instance of ``kind`` (a category or clutter kind) with ``rng``.

    Every parameter is drawn uniformly from its documented range, then
    ``overrides`` (same names) replace drawn values; all are drawn even when
    overridden, so an override leaves the others unchanged. An override must lie
    in the draw range, or in the wider (min, max) a table entry may give as its
    third and fourth values (clutter sizes: the table itself is a "box").
    ``scale_range`` (low, high) draws a per-axis scale applied after the
    canonical shape; ``None`` means no scale (ones).
    """
    table, builder = _lookup(kind)
    drawn = {name: float(rng.uniform(spec[0], spec[1])) for name, spec in table.items()}
    params = {**drawn, **_checked_overrides(kind, table, overrides)}
    scale = _draw_scale(rng, scale_range)
    try:
        canonical = builder(params)
    except ValueError as err:
        raise SceneError(f"cannot build a {kind!r} with {params}: {err}") from err
    return ShapeInstance(kind, params, scale, tuple(scaled(p, scale) for p in canonical))


def _lookup(kind: str):
    """(parameter table, builder) of ``kind``, or a SceneError naming the valid kinds."""
    if kind in CATEGORY_PARAMS:
        return CATEGORY_PARAMS[kind], _CATEGORY_BUILDERS[kind]
    if kind in CLUTTER_PARAMS:
        return CLUTTER_PARAMS[kind], CLUTTER_BUILDERS[kind]
    raise SceneError(f"unknown shape kind {kind!r}; valid kinds are categories "
                     f"{', '.join(CATEGORIES)} and clutter {', '.join(CLUTTER_KINDS)}")


def _checked_overrides(kind: str, table: dict, overrides: dict) -> dict[str, float]:
    """Overrides as floats, each a known parameter of ``kind`` inside its range."""
    out = {}
    for name, value in overrides.items():
        if name not in table:
            raise SceneError(f"{kind!r} has no parameter {name!r}; valid: {', '.join(table)}")
        lo, hi = table[name][-2:]  # (low, high[, min, max]): overrides may use min..max
        try:
            v = float(value)
        except (TypeError, ValueError):
            raise SceneError(f"{kind!r} parameter {name!r} must be a number, "
                             f"got {value!r}") from None
        if not lo <= v <= hi:
            raise SceneError(f"{kind!r} parameter {name!r} = {v!r} is outside its valid range "
                             f"[{lo}, {hi}]; use scale_range for larger or smaller objects")
        out[name] = v
    return out


def _draw_scale(rng: np.random.Generator, scale_range) -> np.ndarray:
    """(3,) per-axis scale drawn uniformly from ``scale_range``; ones for None."""
    if scale_range is None:
        return np.ones(3)
    try:
        lo, hi = (float(s) for s in scale_range)
    except (TypeError, ValueError):
        lo, hi = np.nan, np.nan  # reported below with the value as given
    if not 0 < lo <= hi:
        raise SceneError(f"scale_range must be (low, high) with 0 < low <= high, "
                         f"got {scale_range!r}")
    return rng.uniform(lo, hi, size=3)


# ----------------------------------------------------------- category builders

def _bottle(p: dict) -> tuple[Part, ...]:
    """Round bottle: filleted base, body, tapered shoulder, neck, screw cap."""
    h, r = p["height"], p["radius"]
    r_neck = p["neck_ratio"] * r
    neck_top = h - p["cap_height"] + EMBED  # hidden inside the cap
    z_shoulder = p["shoulder_ratio"] * h
    z_neck = z_shoulder + p["shoulder_fraction"] * (neck_top - z_shoulder)
    corners = [(0, 0), (r, 0), (r, z_shoulder), (r_neck, z_neck), (r_neck, neck_top),
               (0, neck_top)]
    radii = [0, p["base_fillet"], 0.8 * r, 0.6 * (r - r_neck), 0, 0]
    body = lathe(rounded_polyline(corners, radii), "body")
    return body, _cap(r_neck + 0.0015, neck_top - EMBED, h, "cap")


def _cap(radius: float, z0: float, z1: float, name: str) -> Part:
    """Screw cap from ``z0`` to ``z1`` (m) with a rounded top edge."""
    corners = [(0, z0), (radius, z0), (radius, z1), (0, z1)]
    return lathe(rounded_polyline(corners, [0, 0, 0.002, 0]), name)


def _open_vessel(h, r_top, r_bottom, wall, floor, base_fillet, name="body") -> Part:
    """Hollow, open-topped, tapered cylinder (cup, mug): one closed solid wall.

    The profile climbs the outside, rounds over a lip of ``wall`` (m) and
    descends the inside to an inner floor at height ``floor`` (m).
    """
    z_rim = h - wall / 2  # the lip's half circle tops out at h
    r_in_floor = r_bottom + (r_top - r_bottom) * floor / z_rim - wall
    outer = rounded_polyline([(0, 0), (r_bottom, 0), (r_top, z_rim)], [0, base_fillet, 0])
    inner = rounded_polyline([(r_top - wall, z_rim), (r_in_floor, floor), (0, floor)],
                             [0, 0.005, 0])
    return lathe(vessel_profile(outer, inner), name)


def _cup(p: dict) -> tuple[Part, ...]:
    """Tapered drinking cup, hollow with an open top."""
    return (_open_vessel(p["height"], p["top_radius"], p["bottom_ratio"] * p["top_radius"],
                         p["wall"], p["floor"], p["base_fillet"]),)


def _side_handle(x_wall, slope, z_center, reach, half_span, radius) -> Part:
    """D-shaped handle loop in the xz plane on the +x side, a tube on a half ellipse.

    Its ends run horizontally into the support at ``x_wall + slope * (z - z_center)``
    (m), so each flat end cap lies inside the wall it is sunk into.
    """
    phi = np.linspace(0.0, np.pi, 25)
    z = z_center + half_span * np.cos(phi)
    x = x_wall + slope * (z - z_center) + reach * np.sin(phi)
    dz = -half_span * np.sin(phi)
    tangents = np.column_stack([reach * np.cos(phi) + slope * dz, np.zeros_like(phi), dz])
    path = np.column_stack([x, np.zeros_like(phi), z])
    return swept_tube(path, radius, "handle", tangents=tangents)


def _mug(p: dict) -> tuple[Part, ...]:
    """Nearly straight hollow mug with a handle loop sunk into the middle of its wall."""
    h, r_top, wall = p["height"], p["top_radius"], p["wall"]
    r_bottom = p["bottom_ratio"] * r_top
    body = _open_vessel(h, r_top, r_bottom, wall, p["floor"], p["base_fillet"])
    z_c = p["handle_center_ratio"] * h
    slope = (r_top - r_bottom) / (h - wall / 2)
    x_mid_wall = r_bottom + slope * z_c - wall / 2
    handle = _side_handle(x_mid_wall, slope, z_c, p["handle_reach"],
                          p["handle_span_ratio"] * h / 2, p["handle_radius"])
    return body, handle


def _wine_glass(p: dict) -> tuple[Part, ...]:
    """Foot, thin stem and an open elliptic bowl of constant wall, as one lathe.

    The bowl's cavity is an ellipse arc; the outer skin is its outward normal
    offset by ``wall``, which a convex arc never folds, and meets the stem where
    its radius equals the stem radius.
    """
    a, b, wall, r_stem = p["bowl_radius"], p["bowl_depth"], p["wall"], p["stem_radius"]

    def offset(phi):  # outer skin relative to the ellipse centre, (r, z)
        n = np.array([b * np.sin(phi), -a * np.cos(phi)]) / np.hypot(b * np.sin(phi),
                                                                     a * np.cos(phi))
        return np.array([a * np.sin(phi), -b * np.cos(phi)]) + wall * n

    phi_join = brentq(lambda f: offset(f)[0] - r_stem, 0.0, np.pi / 2)
    tf = p["foot_thickness"]
    z_join = tf + p["foot_rise"] + p["stem_height"]
    z_centre = z_join - offset(phi_join)[1]
    foot = rounded_polyline(
        [(0, 0), (p["foot_radius"], 0), (p["foot_radius"], tf), (r_stem, tf + p["foot_rise"]),
         (r_stem, z_join)], [0, 0.45 * tf, 0.45 * tf, 0.006, 0])
    phis = np.linspace(phi_join, p["rim_angle"], 14)[1:]
    outer = np.array([offset(f) for f in phis]) + [0, z_centre]
    back = np.linspace(p["rim_angle"], 0.0, 14)
    inner = np.column_stack([a * np.sin(back), z_centre - b * np.cos(back)])
    inner[-1, 0] = 0.0  # exact pole at the bottom of the cavity
    return (lathe(vessel_profile(np.vstack([foot, outer]), inner), "body"),)


def _spray_bottle(p: dict) -> tuple[Part, ...]:
    """Round bottle with a trigger head: head box on the neck, nozzle and trigger to +x."""
    r, r_neck = p["radius"], p["neck_radius"]
    z_sh = p["body_height"]
    neck_top = z_sh + p["shoulder_height"] + p["neck_height"]
    corners = [(0, 0), (r, 0), (r, z_sh), (r_neck, z_sh + p["shoulder_height"]),
               (r_neck, neck_top), (0, neck_top)]
    radii = [0, p["base_fillet"], 0.6 * (r - r_neck), 0.004, 0, 0]
    body = lathe(rounded_polyline(corners, radii), "body")

    length, hh = p["head_length"], p["head_height"]
    z_head = neck_top - EMBED
    x_back = -r_neck - p["head_back_margin"]
    x_front = x_back + length
    head_size = (length, 2 * (r_neck + p["head_width_margin"]), hh)
    head = transformed(rounded_box(head_size, corner=0.006, edge=0.004, name="head"),
                       make_T(t=[x_back + length / 2, 0.0, z_head]))
    return body, head, _nozzle(p, x_front, z_head + 0.6 * hh), _trigger(p, r_neck, x_front,
                                                                         z_head)


def _nozzle(p: dict, x_front: float, z: float) -> Part:
    """Nozzle cylinder along +x from just inside the head's front face at height ``z``."""
    rn, length = p["nozzle_radius"], p["nozzle_length"] + EMBED
    cylinder = lathe([(0, 0), (rn, 0), (rn, length), (0, length)], "nozzle", segments=24)
    z_to_x = np.array([[0.0, 0, 1], [0, 1, 0], [-1, 0, 0]])  # +90 deg about y: z -> +x
    return transformed(cylinder, make_T(z_to_x, [x_front - EMBED, 0.0, z]))


def _trigger(p: dict, r_neck: float, x_front: float, z_head: float) -> Part:
    """Trigger blade hanging from the head, midway between neck and head front."""
    length, tilt = p["trigger_length"], p["trigger_tilt"]
    blade = box((0.008, 0.012, length), center=(0.0, 0.0, -length / 2), name="trigger")
    c, s = np.cos(tilt), np.sin(tilt)
    foot_forward = np.array([[c, 0, -s], [0, 1, 0], [s, 0, c]])  # -tilt about y
    return transformed(blade, make_T(foot_forward, [(r_neck + x_front) / 2, 0.0,
                                                    z_head + 0.004]))


def _detergent_bottle(p: dict) -> tuple[Part, ...]:
    """Rounded-rectangle jug: handle loop on the +x face, screw cap on top toward -x."""
    lx, wy, h, edge = p["length_x"], p["width_y"], p["height"], p["edge_radius"]
    body = rounded_box((lx, wy, h), p["corner_radius"], edge, name="body")
    # rounded_box shrinks its section uniformly, so the flat top is the section
    # scaled by (1 - k) with k = edge / (wy / 2).
    top_half = np.array([lx / 2, wy / 2]) * (1 - edge / (wy / 2))
    r_cap = p["cap_ratio"] * top_half[1]
    cap = transformed(_cap(r_cap, h - EMBED, h + p["cap_height"], "cap"),
                      make_T(t=[-0.3 * top_half[0], 0.0, 0.0]))
    rt, half_span = p["handle_radius"], p["handle_span"] / 2
    z_c = h - edge - rt - 0.008 - half_span  # the top end stays below the top fillet
    sink = 0.006  # m the handle ends reach into the body
    handle = _side_handle(lx / 2 - sink, 0.0, z_c, p["handle_reach"] + sink, half_span, rt)
    return body, cap, handle


_CATEGORY_BUILDERS = {
    "bottle": _bottle, "cup": _cup, "mug": _mug, "wine_glass": _wine_glass,
    "spray_bottle": _spray_bottle, "detergent_bottle": _detergent_bottle,
}
