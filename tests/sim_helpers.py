"""Small hand-made worlds for tests that need exact geometry."""

import numpy as np

from sim_fakes.world import SimObject, World, make_shape, table_object


def box_object(name, size, centre_xy, *, material="opaque", role="clutter", colour=(0.8, 0.2, 0.2)) -> SimObject:
    """An axis-aligned box of ``size`` (m) standing on the table at ``centre_xy``."""
    shape = make_shape("box", np.random.default_rng(0), scale_range=None,
                       size_x=size[0], size_y=size[1], size_z=size[2])
    T = np.eye(4)
    T[:2, 3] = centre_xy
    return SimObject(name, role, shape, material, np.array(colour), T)


def world_with(*objects, table=True) -> World:
    base = [table_object((1.2, 0.9), 0.04)] if table else []
    return World(base + list(objects))
