"""Point-wise ground-truth interaction types from a demonstration's geometry.

Independent of the log's own computation: no depth, no clusters, no centroids. A tool
point has the type its nearest scripted actor declares (the hand: grasped; a ball in the
mug: in; ...) when that actor's true surface lies within ``th`` of it (signed distance to
the actor's meshes at its true pose; inside counts as 0), and none otherwise.
"""

import numpy as np

from core.transforms import apply
from perception.tactile_log.types import NONE
from sim_fakes.demos.scripts import DemoScript
from sim_fakes.world import SimObject


def actor_objects(script: DemoScript) -> list[SimObject]:
    """One SimObject per actor (the tool first), at its frame-0 pose."""
    return [SimObject(a.name, "target" if i == 0 else "clutter", a.shape, "opaque", np.asarray(a.colour, float),
                      a.poses[0].copy()) for i, a in enumerate(script.actors)]


def ground_truth_types(script: DemoScript, model: np.ndarray, th: float = 0.03) -> np.ndarray:
    """(T,N) uint8 true type of each tool model point (object frame, m) in every frame."""
    objects = actor_objects(script)
    out = np.full((script.frames, len(model)), NONE, np.uint8)
    for t in range(script.frames):
        points = apply(script.tool.poses[t], model)
        best = np.full(len(model), th)
        for actor, obj in zip(script.actors[1:], objects[1:]):
            obj.T_world_object = actor.poses[t]
            d = np.maximum(obj.signed_distance(points), 0.0)
            closer = d < best
            best[closer] = d[closer]
            out[t, closer] = actor.relation
    return out
