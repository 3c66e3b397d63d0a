"""The demonstration objects: the six tools of the seed's OCI set and the things they meet.

Canonical frames as in ``sim_fakes.world.shapes``: metres, origin at the centre of the
resting face, z up, handles along +x. Built from the world's mesh builders, so every
part is closed and watertight and the sim camera and signed distance work on them.
Sizes are drawn from ``TOOL_PARAMS`` ranges with the caller's generator.
"""

import numpy as np

from sim_fakes.world import make_shape
from sim_fakes.world.mesh_builders import Part, box, rounded_box
from sim_fakes.world.shapes import ShapeInstance, _open_vessel

TRAY_FLOOR = 0.012  # m, the tray plate: thicker than the table's depth noise band
TOOLS = ("bowl", "dish", "hammer", "mug", "tray", "spoon")

# The sim camera reports a semantic class per pixel from SEMANTIC_CLASSES, which knows
# only the world's own categories; each tool borrows the nearest one (masks are unused here).
SEMANTIC_STANDIN = {"bowl": "cup", "dish": "cup", "hammer": "box", "mug": "mug", "tray": "flat_box",
                    "spoon": "cup", "hand": "box", "ball": "sphere", "block": "box", "cube": "box"}

TOOL_PARAMS = {  # tool -> parameter -> (low, high) uniform draw (m)
    "bowl": {"height": (0.055, 0.065), "top_radius": (0.07, 0.08), "bottom_radius": (0.035, 0.045)},
    "dish": {"height": (0.02, 0.025), "top_radius": (0.095, 0.11), "bottom_radius": (0.065, 0.075)},
    "hammer": {"head_length": (0.09, 0.11), "head_side": (0.032, 0.038), "handle_length": (0.24, 0.28)},
    "tray": {"size_x": (0.28, 0.32), "size_y": (0.20, 0.24), "rim_height": (0.022, 0.028)},
    "spoon": {"bowl_radius": (0.033, 0.037), "handle_length": (0.15, 0.17)},
}


def _draw(tool: str, rng: np.random.Generator) -> dict:
    return {k: float(rng.uniform(lo, hi)) for k, (lo, hi) in TOOL_PARAMS[tool].items()}


def _instance(kind: str, params: dict, parts) -> ShapeInstance:
    return ShapeInstance(SEMANTIC_STANDIN[kind], params, np.ones(3), tuple(parts))


def make_tool(tool: str, rng: np.random.Generator) -> ShapeInstance:
    """One drawn instance of ``tool`` (one of ``TOOLS``)."""
    if tool == "mug":
        return make_shape("mug", rng, scale_range=None)
    if tool not in TOOL_PARAMS:
        raise ValueError(f"unknown tool {tool!r}; tools are {', '.join(TOOLS)}")
    p = _draw(tool, rng)
    return _instance(tool, p, _BUILDERS[tool](p))


def _bowl(p: dict) -> tuple[Part, ...]:
    return (_open_vessel(p["height"], p["top_radius"], p["bottom_radius"], 0.004, 0.005, 0.012),)


def _dish(p: dict) -> tuple[Part, ...]:
    return (_open_vessel(p["height"], p["top_radius"], p["bottom_radius"], 0.004, 0.005, 0.004),)


def _hammer(p: dict) -> tuple[Part, ...]:
    """Head standing on its striking face at the origin, handle along +x near its top."""
    s, lh, L = p["head_side"], p["head_length"], p["handle_length"]
    head = box((s, s, lh), center=(0.0, 0.0, lh / 2), name="head")
    handle = box((L, 0.024, 0.02), center=(s / 2 - 0.004 + L / 2, 0.0, 0.75 * lh), name="handle")
    return head, handle


def _tray(p: dict) -> tuple[Part, ...]:
    """Flat base plate (``TRAY_FLOOR`` thick) with four rim walls (8 mm thick) around it."""
    sx, sy, rh, w = p["size_x"], p["size_y"], p["rim_height"], 0.008
    base = rounded_box((sx, sy, TRAY_FLOOR), corner=0.02, edge=0.002, name="base")
    rims = [box((sx, w, rh), center=(0.0, sgn * (sy - w) / 2, rh / 2), name=f"rim_y{sgn:+d}") for sgn in (-1, 1)]
    rims += [box((w, sy - 2 * w + 0.004, rh), center=(sgn * (sx - w) / 2, 0.0, rh / 2), name=f"rim_x{sgn:+d}")
             for sgn in (-1, 1)]
    return (base, *rims)


def _spoon(p: dict) -> tuple[Part, ...]:
    """A serving spoon: a shallow bowl at the origin and a handle rising 20 deg along +x."""
    r = p["bowl_radius"]
    bowl = _open_vessel(0.016, r, 0.55 * r, 0.003, 0.003, 0.004)
    bowl = Part(bowl.vertices * [1.25, 1.0, 1.0], bowl.triangles, "bowl")
    L, tilt = p["handle_length"], np.radians(20.0)
    handle = box((L, 0.016, 0.007), center=(L / 2, 0.0, 0.0), name="handle")
    c, s = np.cos(tilt), np.sin(tilt)
    R = np.array([[c, 0, -s], [0, 1, 0], [s, 0, c]])  # handle end rises along +x
    start = np.array([1.25 * r - 0.006, 0.0, 0.013])
    handle = Part(handle.vertices @ R.T + start, handle.triangles, "handle")
    return bowl, handle


_BUILDERS = {"bowl": _bowl, "dish": _dish, "hammer": _hammer, "tray": _tray, "spoon": _spoon}


def make_ball(radius: float) -> ShapeInstance:
    return make_shape("sphere", np.random.default_rng(0), scale_range=None, radius=radius)


def make_block(size) -> ShapeInstance:
    sx, sy, sz = size
    return make_shape("box", np.random.default_rng(0), scale_range=None, size_x=sx, size_y=sy, size_z=sz)
