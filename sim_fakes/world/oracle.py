"""Ground truth behind named doors, so that nothing plans with it by accident.

- ``SceneTruth``: what scoring and records need (the scene's objects and poses, the
  target's surface distance, a top-view height map). The snapshot writes it next to
  what the cell saw and felt; it never feeds a plan.
- ``OracleTarget``: the target's true bounds, axis and radius as a perception
  ``TargetEstimate``, for benchmarks that isolate one phase from segmentation errors.
  Only bench/ and tests/ may use it (``tests/sim/test_oracle_rules.py`` checks), and a
  benchmark's JSON reports ``oracle_uses`` when it did.
"""

import numpy as np

from perception.target_segment import TargetEstimate
from sim_fakes.world.mesh_builders import sample_surface
from sim_fakes.world.world import World


class SceneTruth:
    """Scoring and recording access to a simulated cell's world and true geometry."""

    def __init__(self, cell):
        self._cell = cell

    @property
    def world(self) -> World:
        return self._cell.world

    def objects_record(self) -> list[dict]:
        return [{"name": o.name, "role": o.role, "category": o.shape.category, "material": o.material,
                 "relation": o.relation, "params": o.shape.params, "scale": np.asarray(o.shape.scale).tolist(),
                 "colour_rgb": np.round(o.colour, 4).tolist(), "T_world_object": o.T_world_object.tolist()}
                for o in self.world.objects]

    def geometry_record(self) -> dict:
        """The true-vs-nominal geometry offsets (mm, deg) of this cell."""
        return self._cell.truth.offsets_from(self._cell.config)

    def T_flange_camera(self) -> np.ndarray:
        """The camera's true mount on the Panda's flange (what a calibration should find)."""
        return self._cell.truth.T_flange_camera.copy()

    def target_category(self) -> str:
        return self.world.target.shape.category

    def target_surface_error_mm(self, points_world: np.ndarray) -> float:
        """Mean |signed distance| (mm) of world points to the target's true surface (nan for none)."""
        points_world = np.asarray(points_world, float).reshape(-1, 3)
        if not len(points_world):
            return float("nan")
        return float(np.abs(self.world.target.signed_distance(points_world)).mean() * 1000)


class OracleTarget:
    """The target's true extent for a benchmark; counts its uses so the JSON can say so."""

    def __init__(self, cell):
        self._cell = cell
        self.uses = 0

    def estimate(self) -> TargetEstimate:
        self.uses += 1
        world = self._cell.world
        target = world.target
        points = sample_surface(target.world_parts(), 2000, np.random.default_rng(0))[0]
        lo, hi = target.world_bounds()
        axis = target.T_world_object[:2, 3].copy()
        radius = 0.5 * float(np.hypot(hi[0] - lo[0], hi[1] - lo[1]))
        others = np.vstack([sample_surface(o.world_parts(), 400, np.random.default_rng(1))[0]
                            for o in world.objects if o.role == "clutter"] or [np.zeros((0, 3))])
        return TargetEstimate(points, lo, hi, axis, radius, others)
