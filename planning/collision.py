"""Collision checks for one arm with coal, through Pinocchio's geometry model.

Two kinds of check, both on primitive shapes from the robot's URDF:
- self-collision between links, over the pairs left after pruning links that share
  a joint (adjacent links overlap at their joint by construction);
- the moving links against box obstacles (the table, known objects' bounding boxes)
  given per call in the robot's base frame.
Links fixed to the base are left out of obstacle checks: the base stands on the table
by design, and a fixed link cannot move into anything.
"""

from dataclasses import dataclass, field
from functools import cached_property

import coal
import numpy as np
import pinocchio as pin

from planning._checks import as_positive_vector, as_transform


@dataclass(frozen=True, eq=False)
class Box:
    """A box: an obstacle, or a tool shape attached to the arm.

    ``half_extents`` (m) along the box's own axes. ``T_ref_box`` is the pose of the
    box centre in ``ref``: the robot's base frame for obstacles, the tool frame
    (``tool0`` / ``panda_flange``) for shapes passed as ``tool_boxes`` to a loader.
    """

    name: str
    half_extents: np.ndarray
    T_ref_box: np.ndarray = field(default_factory=lambda: np.eye(4))

    def __post_init__(self):
        h = as_positive_vector(f"Box {self.name!r} half_extents", self.half_extents, 3)
        T = as_transform(f"Box {self.name!r} T_ref_box", self.T_ref_box).copy()
        h.flags.writeable = T.flags.writeable = False  # coal shapes below are cached
        object.__setattr__(self, "half_extents", h)
        object.__setattr__(self, "T_ref_box", T)

    def expressed_in(self, T_new_ref: np.ndarray) -> "Box":
        """The same box with its pose in another frame: ``T_new_box = T_new_ref @ T_ref_box``.

        E.g. a table known in ``world``: ``table.expressed_in(T_ur5base_world)``.
        """
        return Box(self.name, self.half_extents, as_transform("T_new_ref", T_new_ref) @ self.T_ref_box)

    @cached_property
    def coal_shape(self) -> coal.Box:
        return coal.Box(*(2.0 * self.half_extents))

    @cached_property
    def coal_transform(self) -> coal.Transform3s:
        return coal.Transform3s(self.T_ref_box[:3, :3], self.T_ref_box[:3, 3])


def table_box(top_z_m: float = 0.0, half_x_m: float = 1.0, half_y_m: float = 1.0,
              thickness_m: float = 0.05, name: str = "table") -> Box:
    """A table slab in the base frame, its top face at ``z = top_z_m``."""
    T = np.eye(4)
    T[2, 3] = top_z_m - thickness_m / 2.0
    return Box(name, np.array([half_x_m, half_y_m, thickness_m / 2.0]), T)


@dataclass(frozen=True)
class CollisionReport:
    """Colliding pairs at one configuration: (robot link, other link or obstacle name)."""

    pairs: tuple[tuple[str, str], ...]

    @property
    def in_collision(self) -> bool:
        return bool(self.pairs)

    def __str__(self) -> str:
        if not self.pairs:
            return "no collision"
        return "collision: " + ", ".join(f"{a} <-> {b}" for a, b in self.pairs)


def attach_tool_boxes(model: pin.Model, geom_model: pin.GeometryModel, tool_frame: str,
                      boxes) -> None:
    """Add ``boxes`` (poses in the tool frame) to ``geom_model``, rigid with the tool."""
    fid = model.getFrameId(tool_frame)
    frame = model.frames[fid]
    for box in boxes:
        placement = frame.placement * pin.SE3(box.T_ref_box)
        geom_model.addGeometryObject(
            pin.GeometryObject(box.name, frame.parentJoint, fid, placement, box.coal_shape))


class CollisionChecker:
    """Self and obstacle collision for one arm; holds its own Pinocchio data.

    Obstacles become geometry objects on the universe joint, checked with the self
    pairs in one C++ pass. The merged model is rebuilt only when a call passes a
    different obstacle sequence (boxes compared by identity, then by value), so a
    planner checking many configurations against one scene pays the rebuild once. Not thread-safe (placements are updated in place): one
    checker per thread.
    """

    def __init__(self, model: pin.Model, geom_model: pin.GeometryModel,
                 disabled_link_pairs: frozenset[frozenset[str]] = frozenset()):
        self._model = model
        self._robot_geom = geom_model
        self._names = [self._link_name(g) for g in geom_model.geometryObjects]
        self._self_pairs = list(self._allowed_pairs(disabled_link_pairs))
        self._moving = [i for i, g in enumerate(geom_model.geometryObjects) if g.parentJoint != 0]
        self._data = model.createData()
        self._scene: tuple[Box, ...] | None = None
        self._use_scene(())

    @property
    def n_self_pairs(self) -> int:
        return len(self._self_pairs)

    def self_pair_names(self) -> list[tuple[str, str]]:
        """The link pairs checked for self-collision (after pruning), without repeats."""
        return list(dict.fromkeys((self._names[i], self._names[j]) for i, j in self._self_pairs))

    def colliding(self, q: np.ndarray, obstacles=()) -> bool:
        """True when any checked pair collides at ``q`` (stops at the first)."""
        self._use_scene(obstacles)
        pin.updateGeometryPlacements(self._model, self._data, self._geom, self._gdata, q)
        return bool(pin.computeCollisions(self._geom, self._gdata, True))

    def report(self, q: np.ndarray, obstacles=()) -> CollisionReport:
        """Every colliding pair at ``q``, by name (slower: checks all pairs, reads all results)."""
        self._use_scene(obstacles)
        geom, gdata = self._geom, self._gdata
        pin.updateGeometryPlacements(self._model, self._data, geom, gdata, q)
        if not pin.computeCollisions(geom, gdata, False):
            return CollisionReport(())
        names = self._scene_names
        hits = (
            (names[p.first], names[p.second])
            for p, r in zip(geom.collisionPairs, gdata.collisionResults) if r.isCollision())
        return CollisionReport(tuple(dict.fromkeys(hits)))

    def _use_scene(self, obstacles) -> None:
        boxes = tuple(obstacles)
        if self._scene is not None and len(boxes) == len(self._scene) and all(
                _same_box(a, b) for a, b in zip(boxes, self._scene)):
            return
        for b in boxes:
            if not isinstance(b, Box):
                raise TypeError(f"obstacles must be planning Box objects, got {type(b).__name__}")
        geom = pin.GeometryModel(self._robot_geom)  # copy; the robot's own model stays clean
        first = geom.ngeoms
        for b in boxes:
            geom.addGeometryObject(pin.GeometryObject(
                f"obstacle:{b.name}", 0, 0, pin.SE3(b.T_ref_box), b.coal_shape))
        pairs = self._self_pairs + [(i, first + k) for k in range(len(boxes)) for i in self._moving]
        for i, j in pairs:
            geom.addCollisionPair(pin.CollisionPair(i, j))
        self._geom, self._gdata = geom, pin.GeometryData(geom)
        self._scene, self._scene_names = boxes, self._names + [b.name for b in boxes]

    def _link_name(self, g: pin.GeometryObject) -> str:
        frame = self._model.frames[g.parentFrame]
        # URDF collision shapes carry their link's frame; attached tool boxes keep their own name.
        return frame.name if g.name.startswith(frame.name + "_") else g.name

    def _allowed_pairs(self, disabled: frozenset[frozenset[str]]):
        parents = self._model.parents
        objs = self._robot_geom.geometryObjects
        for i in range(len(objs)):
            for j in range(i + 1, len(objs)):
                ji, jj = objs[i].parentJoint, objs[j].parentJoint
                if ji == jj or parents[ji] == jj or parents[jj] == ji:
                    continue  # same body or adjacent bodies: they touch at the joint by design
                if frozenset((self._names[i], self._names[j])) in disabled:
                    continue
                yield i, j


def _same_box(a: Box, b: Box) -> bool:
    return a is b or (isinstance(a, Box) and a.name == b.name
                      and np.array_equal(a.half_extents, b.half_extents)
                      and np.array_equal(a.T_ref_box, b.T_ref_box))
