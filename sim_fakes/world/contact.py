"""Contact of a simulated arm's bodies with the world, and what it does.

Every body (links, gripper housing, fingers, camera) is a set of surface points
(``bodies.py``). At each checked configuration the points' signed distance into
the world's objects gives a penetration per (body, object) pair; its force is
``stiffness x deepest penetration`` along the object's surface normal there, except for
the fingers, whose pads are compliant: ``k per point x`` the summed penetration, the
pads' own stiffness (``pads.py``), so the arm and the taxels feel the same load. A
movable object pressed harder than its friction allows slides or tips
(``physics.push``), so the contact carries only that force; the table and heavy
pushes do not give way. The largest force is compared with the arm's stop force
by the arm (``SimArm``). Self-collision uses the kinematic model's coal pairs.
"""

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from config.simulation_models import ContactModel
from core.transforms import apply
from planning.kinematics import RobotModel
from sim_fakes.world.bodies import Body
from sim_fakes.world.physics import push
from sim_fakes.world.world import World



@dataclass(frozen=True)
class Contact:
    """One body pressing into one object (world frame)."""

    body: str
    object: str
    force_n: float  # after any push resolved it
    depth_m: float
    point_world: np.ndarray
    normal_world: np.ndarray  # out of the object: the direction of the force on the arm


@dataclass
class ContactState:
    """All contacts at one configuration; ``force_world`` is their sum on the arm (N)."""

    contacts: list[Contact] = field(default_factory=list)
    self_collision: bool = False

    @property
    def max_force_n(self) -> float:
        return max((c.force_n for c in self.contacts), default=0.0)

    @property
    def force_world(self) -> np.ndarray:
        return sum((c.normal_world * c.force_n for c in self.contacts), np.zeros(3))

    def worst(self) -> Contact | None:
        return max(self.contacts, key=lambda c: c.force_n, default=None)


class ArmContact:
    """Contacts of one arm's bodies; ``tool_pose(q)`` and ``link_poses(q)`` are world-frame poses.

    ``extra_bodies()`` returns bodies whose points are already in the tool frame but may
    change with state (the fingers follow the jaw opening). ``ignore()`` names objects not
    to push (a grasped object moves with the gripper instead).
    """

    def __init__(self, world: World, model: RobotModel, T_world_base: np.ndarray, links: tuple[Body, ...],
                 tool_bodies: Callable[[], list[Body]], params: ContactModel,
                 ignore: Callable[[], tuple[str, ...]] = lambda: ()):
        self.world, self.model, self.T_world_base, self.links = world, model, T_world_base, links
        self.tool_bodies, self.params, self.ignore = tool_bodies, params, ignore
        self.pad_stiffness: dict[str, float] = {}  # body -> N/m per penetrating point: compliant finger pads

    def _body_points(self, q) -> list[tuple[str, np.ndarray]]:
        frames = self.model.frame_poses(q)
        T_world_tool = self.T_world_base @ frames[self.model.tool_frame]
        out = [(b.name, apply(self.T_world_base @ frames[b.frame], b.points)) for b in self.links]
        return out + [(b.name, apply(T_world_tool, b.points)) for b in self.tool_bodies()]

    def evaluate(self, q, *, resolve: bool = True) -> ContactState:
        """Contacts at joint values ``q``; with ``resolve`` pushes move the objects they press."""
        state = ContactState(self_collision=bool(self.model.in_collision(q)))
        skip = self.ignore()
        bounds = [(o.world_bounds(), o.name) for o in self.world.objects if o.name not in skip]
        for name, pts in self._body_points(q):
            lo, hi = pts.min(axis=0), pts.max(axis=0)
            near = tuple(n for (b_lo, b_hi), n in bounds if np.all(lo <= b_hi) and np.all(hi >= b_lo))
            if not near:  # the body's box meets no object's box: no contact, no distance queries
                continue
            far = tuple(n for _, n in bounds if n not in near)
            sdf, owner = self.world.signed_distance(pts, skip=skip + far, max_distance_m=0.0)
            inside = sdf < 0
            for index in np.unique(owner[inside]):
                obj = self.world.objects[index]
                mine = inside & (owner == index)
                k = np.flatnonzero(mine)[np.argmin(sdf[mine])]
                per_point = self.pad_stiffness.get(name)
                force = (per_point * float(-sdf[mine].sum()) if per_point is not None
                         else self.params.stiffness_n_per_m * float(-sdf[k]))
                state.contacts.append(self._contact(name, obj, pts[k], -sdf[k], force, resolve))
        return state

    def _contact(self, body: str, obj, point: np.ndarray, depth: float, force: float, resolve: bool) -> Contact:
        normal = obj.surface_normals(point[None])[0]
        if resolve:
            force = push(self.world, obj, -normal, depth, force, float(point[2]),
                         friction=self.params.table_friction, density=self.params.object_density_kg_m3)
        return Contact(body, obj.name, float(force), float(depth), point, normal)
