"""Hand-built point clouds for the tactile-log tests (camera frame, m, gravity along +y).

The camera looks horizontally along +z, so "down" is +y (optical y) and heights are -y.
"""

import numpy as np

GRAVITY = np.array([0.0, 1.0, 0.0])
TABLE_Y = 0.10  # the table top: 10 cm below the optical axis


def grid(x, y, z, step=0.004) -> np.ndarray:
    """Points on an axis-aligned box's surface spanning the (lo, hi) ranges x, y, z."""
    axes = [np.arange(lo, hi + 1e-9, step) for lo, hi in (x, y, z)]
    pts = []
    for k in range(3):
        others = [axes[j] for j in range(3) if j != k]
        a, b = np.meshgrid(*others, indexing="ij")
        for v in ((x, y, z)[k]):
            cols = [None, None, None]
            cols[k] = np.full(a.size, v)
            rest = [j for j in range(3) if j != k]
            cols[rest[0]], cols[rest[1]] = a.ravel(), b.ravel()
            pts.append(np.column_stack(cols))
    return np.unique(np.round(np.vstack(pts), 6), axis=0)


def table(centre_z=0.6, half=0.3, step=0.006) -> np.ndarray:
    x, z = np.meshgrid(np.arange(-half, half, step), np.arange(centre_z - half, centre_z + half, step))
    return np.column_stack([x.ravel(), np.full(x.size, TABLE_Y), z.ravel()])


def cup(radius=0.04, height=0.08, centre=(0.0, TABLE_Y, 0.6), step=0.004) -> np.ndarray:
    """An open cylinder (wall and floor) standing on the table; model points in its object frame
    (origin at the bottom centre, y down like the camera)."""
    a = np.arange(0, 2 * np.pi, step / radius)
    h = np.arange(0, height, step)
    A, H = np.meshgrid(a, h)
    wall = np.column_stack([radius * np.cos(A).ravel(), -H.ravel(), radius * np.sin(A).ravel()])
    r = np.arange(0, radius, step)
    R, B = np.meshgrid(r, np.arange(0, 2 * np.pi, 0.2))
    floor = np.column_stack([(R * np.cos(B)).ravel(), np.zeros(R.size), (R * np.sin(B)).ravel()])
    return np.vstack([wall, floor])


def ball(centre, radius=0.015, n=300, seed=0) -> np.ndarray:
    v = np.random.default_rng(seed).normal(size=(n, 3))
    return np.asarray(centre) + radius * v / np.linalg.norm(v, axis=1, keepdims=True)
