"""Clutter shapes of the simulated table: boxes, cans, cylinders, spheres, slabs.

Canonical frame as for the target categories: origin at the centre of the
resting face, z up, z = 0 the table plane, sizes in metres. ``CLUTTER_PARAMS``
documents the uniform draw range of every instance parameter; overrides passed to
``make_shape`` may go further, to the (min, max) given after it.
"""

import numpy as np

from sim_fakes.world.mesh_builders import Part, box, lathe, rounded_box

# Any size an override may ask for (m): the world's table itself is a "box".
SIZE = (0.001, 10.0)
RADIUS = (0.0005, 1.0)

# kind -> parameter -> (low, high) of its uniform draw, then the (min, max) an
# override may use; metres.
CLUTTER_PARAMS: dict[str, dict[str, tuple[float, ...]]] = {
    "box": {  # cereal, tea and shoe boxes
        "size_x": (0.04, 0.20, *SIZE), "size_y": (0.04, 0.15, *SIZE),
        "size_z": (0.03, 0.15, *SIZE),
    },
    "can": {  # tuna (r 0.042, h 0.04) to soda and food cans (r 0.033-0.038, h 0.12)
        "radius": (0.026, 0.042, 0.01, 1.0),  # the rim details need r > 6 mm
        "height": (0.045, 0.16, 0.015, 2.0),
    },
    "cylinder": {  # jars, tubes, plain turned parts
        "radius": (0.015, 0.05, *SIZE), "height": (0.03, 0.20, *SIZE),
    },
    "sphere": {  # balls and fruit
        "radius": (0.025, 0.06, *SIZE),
    },
    "flat_box": {  # books, lids, trays: rests on or leans against the target
        "size_x": (0.12, 0.26, *SIZE), "size_y": (0.08, 0.19, *SIZE),
        "thickness": (0.008, 0.035, *SIZE),
    },
    "rounded_box": {  # soap bars, tissue packs, food containers
        "size_x": (0.05, 0.16, *SIZE), "size_y": (0.04, 0.12, *SIZE),
        "size_z": (0.03, 0.12, *SIZE),
        "corner_radius": (0.005, 0.015, *RADIUS),  # clamped to the half sizes
        "edge_radius": (0.003, 0.01, 0.0, 1.0),    # 0: sharp top and bottom edges
    },
}


def _box(p: dict) -> tuple[Part, ...]:
    size = (p["size_x"], p["size_y"], p["size_z"])
    return (box(size, center=(0.0, 0.0, p["size_z"] / 2), name="body"),)


def _flat_box(p: dict) -> tuple[Part, ...]:
    size = (p["size_x"], p["size_y"], p["thickness"])
    return (box(size, center=(0.0, 0.0, p["thickness"] / 2), name="body"),)


def _rounded_box(p: dict) -> tuple[Part, ...]:
    size = (p["size_x"], p["size_y"], p["size_z"])
    return (rounded_box(size, p["corner_radius"], p["edge_radius"], name="body"),)


def _can(p: dict) -> tuple[Part, ...]:
    """Drawn-steel can: domed bottom standing on a ring, necked top with a raised seam.

    The millimetre details give the fake camera and fingers real rim edges to find.
    """
    r, h = p["radius"], p["height"]
    mm = 0.001
    profile = [
        (0.0, 4 * mm),              # bottom dome, recessed above the table
        (r - 6 * mm, 1.5 * mm),
        (r - 4 * mm, 0.0),          # the standing ring
        (r, 6 * mm),                # bottom bevel
        (r, h - 8 * mm),            # body wall
        (r - 3 * mm, h - 2 * mm),   # neck-in
        (r - 3 * mm, h),            # seam
        (r - 5 * mm, h),
        (r - 5.5 * mm, h - 2.5 * mm),  # recessed lid
        (0.0, h - 2.5 * mm),
    ]
    return (lathe(profile, "body"),)


def _cylinder(p: dict) -> tuple[Part, ...]:
    r, h = p["radius"], p["height"]
    return (lathe([(0.0, 0.0), (r, 0.0), (r, h), (0.0, h)], "body"),)


def _sphere(p: dict) -> tuple[Part, ...]:
    r = p["radius"]
    a = np.linspace(0.0, np.pi, 25)
    profile = np.column_stack([r * np.sin(a), r * (1 - np.cos(a))])
    profile[[0, -1], 0] = 0.0  # exact poles: sin(pi) is not 0 in floating point
    return (lathe(profile, "body"),)


CLUTTER_BUILDERS = {
    "box": _box, "can": _can, "cylinder": _cylinder, "sphere": _sphere,
    "flat_box": _flat_box, "rounded_box": _rounded_box,
}
