"""Ground truth standing in for the phases that are not built yet (declutter's segmentation, issue 14).

ORACLE: everything here reads the simulated world's truth. ``cell explore --sim`` and
``bench/exploration.py`` use it and say so (``oracle_used`` in their outputs);
the real cell passes the segmentation's results to ``run_exploration`` instead.
"""

import numpy as np

from controller.phases.explore import ExplorationTarget
from sim_fakes.world import sample_surface

ORACLE_USED = (
    "target_segment: the sim camera's ground-truth instance mask (stands in for perception/segmentation)",
    "transparent: the target's true material (stands in for the RGB-vs-depth IoU heuristic)",
    "region: the target's true bounds grown by exploration.region_margin_m (stands in for the declutter top view)",
    "target box (the prior of the gain's target region): the target's true bounds (stands in for its segment's box)",
    "obstacle_points: surface samples of every other object (stands in for the scene segmentation)",
)
OBSTACLE_SAMPLES = 3000  # per object


def oracle_target(cell, rng: np.random.Generator) -> ExplorationTarget:
    """The exploration inputs, read from the simulated world's ground truth."""
    world, margin = cell.world, cell.config.exploration.region_margin_m
    target = world.target
    box_lo, box_hi = target.world_bounds()
    lo, hi = box_lo - margin, box_hi + margin
    lo[2] = max(lo[2], 0.0)  # the table top bounds the region from below
    index = world.objects.index(target)
    others = [sample_surface(o.world_parts(), OBSTACLE_SAMPLES, rng)[0]
              for o in world.objects if o.role == "clutter"]
    return ExplorationTarget(lo, hi, target.material == "transparent", oracle_segmenter(cell, index),
                             np.vstack(others) if others else np.zeros((0, 3)), box_lo.copy(), box_hi.copy(),
                             target.shape.category)


def oracle_segmenter(cell, index: int):
    """segment(frame): the target's pixels from the camera's ground truth of the last capture."""
    def segment(frame):
        return cell.camera.last_truth.instance == index + 1
    return segment
