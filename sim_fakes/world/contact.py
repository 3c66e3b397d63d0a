"""Contact of a simulated arm's bodies with the world, and what it does.

Every body (links, gripper housing, fingers, camera) is a set of surface points
(``bodies.py``). At each checked configuration the points' signed distance into
the world's objects gives a penetration per (body, object) pair; its force is
``stiffness x deepest penetration`` along the contact's normal, except for
the fingers, whose pads are compliant: ``k per point x`` the summed penetration, the
pads' own stiffness (``pads.py``), so the arm and the taxels feel the same load. The
normal and the penetrations are the minimum-translation ones (``contact_normal``). A
movable object pressed harder than its friction allows slides or tips
(``physics.push``), so the contact carries only that force; the table and heavy
pushes do not give way. The largest force is compared with the arm's stop force
by the arm (``SimArm``). Self-collision uses the kinematic model's coal pairs.
"""

from dataclasses import dataclass, field
from itertools import combinations
from typing import Callable

import numpy as np

from config.schema import ContactModel
from core.transforms import apply
from planning.kinematics import RobotModel
from sim_fakes.world.bodies import Body
from sim_fakes.world.physics import push
from sim_fakes.world.world import World

SAME_FACE_COS = 0.9  # nearest-face normals this close (about 25 deg) are one face
ENTRY_COS = 0.2  # a body comes in through a face only when moving into it at least this steeply
MIN_MOTION_M = 1e-5  # a body that moved less than this since the last step has no heading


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
        self._normals: dict[tuple[str, str], np.ndarray] = {}  # (body, object) -> its normal at the last step
        self._last_points: dict[str, np.ndarray] = {}  # body -> its points (world) at the last resolved step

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
        previous, current = self._last_points, {}
        for name, pts in self._body_points(q):
            current[name] = pts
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
                kept = self._normals.get((name, obj.name))
                before = previous.get(name)
                motion = (pts[mine] - before[mine]).mean(axis=0) if before is not None and len(before) == len(pts) else None
                normal, along = contact_normal(obj, pts[mine], -sdf[mine], () if kept is None else (kept,), motion)
                # The load stays the nearest-surface penetration's (what the pads and the arm have always
                # felt): read along a marched normal, a finger on a thin rim or handle read its whole
                # thickness and protective-stopped the main job's touches. The push resolves ``along``.
                per_point = self.pad_stiffness.get(name)
                force = (per_point * float(-sdf[mine].sum()) if per_point is not None
                         else self.params.stiffness_n_per_m * float(-sdf[k]))
                state.contacts.append(self._contact(name, obj, pts[k], -sdf[k], force, normal, resolve,
                                                    push_m=float(along.max())))
        if resolve:  # the next step's contact may go on along the face this one pressed; a lost contact forgets it
            self._normals = {(c.body, c.object): c.normal_world for c in state.contacts}
            self._last_points = current
        return state

    def _contact(self, body: str, obj, point: np.ndarray, depth: float, force: float, normal: np.ndarray,
                 resolve: bool, push_m: float) -> Contact:
        """``depth``: the deepest point's nearest-surface penetration (m); ``push_m``: how far the body is in
        along ``normal``, which a push that gives way resolves."""
        if resolve:
            force = push(self.world, obj, -normal, push_m, force, float(point[2]),
                         friction=self.params.table_friction, density=self.params.object_density_kg_m3)
        return Contact(body, obj.name, float(force), float(depth), point, normal)


def contact_normal(obj, points: np.ndarray, depths: np.ndarray, previous: tuple[np.ndarray, ...] = (),
                   motion: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(outward normal (world, unit), each point's penetration along it (m)) of a body's contact with
    ``obj``, whose penetrating ``points`` lie ``depths`` (m) from its nearest surface and moved by
    ``motion`` (m, world; None: unknown) since the last step.

    Candidates: the faces nearest the points, the ``previous`` step's normal of this contact (the face
    it came in through, which a point 3 mm in no longer has nearest) and the directions halfway
    between any two of those (an edge, a corner). A body comes in only through a face it moves into
    (``ENTRY_COS``); when none of them faces the motion, the contact pushes along it. Of those left,
    the normal is the one along which the least translation takes every point out (the minimum
    translation direction, as penalty-based contact solvers take it).

    The nearest surface of the deepest point alone misread a body that went into a thin object
    further than its distance to another face, which a 4 mm body-point spacing and 1-3 mm arm steps
    make common: a finger sweeping a 5-6 mm lid from the side read as pressing it up or down, and its
    penetration (capped at the lid's half thickness) as a force too small to slide it, so the lid
    never gave way and the pushing finger protective-stopped at 50 N. When every nearest face agrees
    (within ``SAME_FACE_COS``) and faces the motion, that face and the distances to it are the answer,
    without marching."""
    deepest = int(np.argmax(depths))
    normals = obj.surface_normals(points)
    heading = None
    if motion is not None and np.linalg.norm(motion) > MIN_MOTION_M:
        heading = motion / np.linalg.norm(motion)
    faces = [normals[deepest]]
    for n in normals:
        if all(n @ c < SAME_FACE_COS for c in faces):
            faces.append(n)
    if len(faces) == 1 and (heading is None or faces[0] @ heading < -ENTRY_COS):
        return faces[0], depths
    candidates = list(faces)
    for n in previous:
        if all(n @ c < SAME_FACE_COS for c in candidates):
            candidates.append(n)
    # A body pressing into an edge or a corner goes out between the faces that meet there.
    for a, b in combinations(list(candidates), 2):
        if np.linalg.norm(a + b) > 0.5:
            candidates.append((a + b) / np.linalg.norm(a + b))
    if heading is not None:
        candidates = [n for n in candidates if n @ heading < -ENTRY_COS] or [-heading]
    best, best_along = candidates[0], None
    for n in candidates:
        along = obj.exit_distances(points, n, max_m=np.inf if best_along is None else best_along.max())
        if np.all(np.isfinite(along)) and (best_along is None or along.max() < best_along.max()):
            best, best_along = n, along
    return (best, best_along) if best_along is not None else (faces[0], depths)
