"""Small builders of closed, watertight, outward-oriented triangle meshes, and
the measures the simulated world takes of them (volume, signed distance, samples).

Every builder returns a :class:`Part`: one closed surface whose triangles are
counter-clockwise seen from outside, so that signed volumes are positive and
``RaycastingScene.compute_signed_distance`` is negative inside. Shapes that are
not one such surface are unions of parts (see ``sim_fakes/world/shapes.py``).

Profiles are 2-D polylines in the ``(r, z)`` half-plane of a surface of
revolution (metres). A lathe profile runs from a pole on the axis (r = 0),
counter-clockwise around the solid's cross-section, to a second pole on the
axis; the axis closes it. It must be a simple polygon with r > 0 between the poles.
"""

from dataclasses import dataclass

import numpy as np

ARC_STEP = np.pi / 12  # rad per fillet segment: smooth at camera range, few triangles
LIP_SEGMENTS = 6  # a 2-4 mm lip needs no more


@dataclass(frozen=True, eq=False)
class Part:
    """One closed watertight surface in the object's canonical frame (metres).

    ``eq=False``: parts hold arrays, so equality is identity; compare vertices
    explicitly. The arrays are private copies but stay writeable, because
    open3d's legacy vector constructors refuse read-only arrays; treat them as
    read-only anyway (builders return new parts instead of editing).
    """

    vertices: np.ndarray  # (V,3) float64
    triangles: np.ndarray  # (F,3) int32, counter-clockwise seen from outside
    name: str

    def __post_init__(self):
        v = np.array(self.vertices, dtype=np.float64)
        f = np.array(self.triangles, dtype=np.int32)
        if v.ndim != 2 or v.shape[1] != 3 or f.ndim != 2 or f.shape[1] != 3:
            raise ValueError(f"part {self.name!r}: need (V,3) vertices and (F,3) triangles, "
                             f"got {v.shape} and {f.shape}")
        if f.size and (f.min() < 0 or f.max() >= len(v)):
            raise ValueError(f"part {self.name!r}: triangle index out of range 0..{len(v) - 1}")
        object.__setattr__(self, "vertices", v)
        object.__setattr__(self, "triangles", f)


# ----------------------------------------------------------------- 2-D profiles

def _arc_points(center, start, angle: float, segments: int | None = None) -> np.ndarray:
    """Points of an arc around ``center`` from ``start`` through ``angle`` rad (CCW > 0)."""
    n = segments or max(2, int(np.ceil(abs(angle) / ARC_STEP)))
    s = np.linspace(0.0, angle, n + 1)
    v = np.asarray(start, float) - center
    c, sn = np.cos(s)[:, None], np.sin(s)[:, None]
    return center + c * v + sn * np.array([-v[1], v[0]])


def _fillet(prev_pt, corner, next_pt, radius: float) -> np.ndarray:
    """Arc points replacing ``corner`` by a circular fillet tangent to both segments.

    The tangent length is clamped to half of each adjacent segment, so fillets of
    neighbouring corners never overlap (the radius shrinks instead).
    """
    a, p, b = (np.asarray(x, float) for x in (prev_pt, corner, next_pt))
    u1 = (p - a) / np.linalg.norm(p - a)
    u2 = (b - p) / np.linalg.norm(b - p)
    cross = u1[0] * u2[1] - u1[1] * u2[0]
    turn = np.arccos(np.clip(u1 @ u2, -1.0, 1.0))
    if radius <= 0 or turn < 1e-6:
        return p[None]
    d = min(radius * np.tan(turn / 2), 0.5 * np.linalg.norm(p - a), 0.5 * np.linalg.norm(b - p))
    r = d / np.tan(turn / 2)
    t1 = p - d * u1
    left = np.array([-u1[1], u1[0]]) * np.sign(cross)  # unit normal toward the turn
    return _arc_points(t1 + r * left, t1, np.sign(cross) * turn)


def rounded_polyline(points, radii) -> np.ndarray:
    """(N,2) polyline with interior corner i rounded by a fillet of ``radii[i]`` (m).

    End points are kept as they are; ``radii[0]`` and ``radii[-1]`` are ignored.
    """
    pts = np.asarray(points, float)
    out = [pts[:1]]
    for i in range(1, len(pts) - 1):
        out.append(_fillet(pts[i - 1], pts[i], pts[i + 1], radii[i]))
    out.append(pts[-1:])
    return np.vstack(out)


def lip_arc(outer_rim, inner_rim) -> np.ndarray:
    """Interior points of the half circle over the rim from the outer to the inner wall.

    The chord from ``outer_rim`` to ``inner_rim`` is the wall thickness; the arc
    bulges to its left (upwards for a profile walked counter-clockwise).
    """
    o, i = np.asarray(outer_rim, float), np.asarray(inner_rim, float)
    return _arc_points((o + i) / 2, o, np.pi, LIP_SEGMENTS)[1:-1]


def vessel_profile(outer, inner) -> np.ndarray:
    """Profile of an open-topped hollow solid: outer wall up, over the lip, inner wall down.

    ``outer`` runs from the bottom pole to the outer rim, ``inner`` from the inner
    rim to the inner-floor pole; both are (N,2) ``(r, z)`` arrays in metres.
    """
    return np.vstack([outer, lip_arc(outer[-1], inner[0]), inner])


# ------------------------------------------------------------------- 3-D meshes

def circle_section(segments: int = 48) -> np.ndarray:
    """(segments,2) unit circle, counter-clockwise seen from +z."""
    a = np.linspace(0.0, 2 * np.pi, segments, endpoint=False)
    return np.column_stack([np.cos(a), np.sin(a)])


def rounded_rect_section(half_x: float, half_y: float, corner: float,
                         corner_segments: int = 6) -> np.ndarray:
    """Counter-clockwise rounded rectangle (m) centred on the origin, star-shaped.

    Straight sides are single segments; each corner arc has ``corner_segments``.
    """
    corner = min(corner, 0.999 * half_x, 0.999 * half_y)
    centres = [(half_x - corner, half_y - corner), (corner - half_x, half_y - corner),
               (corner - half_x, corner - half_y), (half_x - corner, corner - half_y)]
    pts = []
    for k, (cx, cy) in enumerate(centres):
        a = np.linspace(k * np.pi / 2, (k + 1) * np.pi / 2, corner_segments + 1)
        pts.append(np.column_stack([cx + corner * np.cos(a), cy + corner * np.sin(a)]))
    return np.vstack(pts)


def lathe(profile, name: str, section=None, segments: int = 48) -> Part:
    """Surface of revolution of a ``(r, z)`` profile (m) about the z axis.

    The profile starts and ends on the axis (those become single pole vertices)
    and is walked counter-clockwise, so triangles face outward. ``section``
    generalises the circle: ring i is ``r_i * section`` at height ``z_i``, so a
    star-shaped section (e.g. a rounded rectangle with r in [0, 1]) gives a
    non-circular solid of the same topology.
    """
    prof = np.asarray(profile, float)
    sec = circle_section(segments) if section is None else np.asarray(section, float)
    if abs(prof[0, 0]) > 1e-12 or abs(prof[-1, 0]) > 1e-12:
        raise ValueError(f"lathe {name!r}: profile must start and end on the axis (r = 0)")
    rings = prof[1:-1]
    if np.any(rings[:, 0] <= 0):
        raise ValueError(f"lathe {name!r}: interior profile points need r > 0")
    m, n = len(rings), len(sec)
    ring_xyz = np.concatenate([np.column_stack([r * sec, np.full(n, z)]) for r, z in rings])
    verts = np.vstack([[0.0, 0.0, prof[0, 1]], ring_xyz, [0.0, 0.0, prof[-1, 1]]])
    return Part(verts, _tube_triangles(m, n, first=1, start_pole=0, end_pole=len(verts) - 1),
                name)


def _tube_triangles(rings: int, n: int, first: int, start_pole: int, end_pole: int):
    """Triangles of ``rings`` rings of ``n`` vertices capped by two pole fans.

    Ring i vertex j has index ``first + i*n + j``. Outward when the ring angle
    increases counter-clockwise about the direction from start to end pole.
    """
    j = np.arange(n)
    jn = (j + 1) % n
    tris = [np.column_stack([np.full(n, start_pole), first + jn, first + j])]
    for i in range(rings - 1):
        a, b = first + i * n + j, first + i * n + jn
        c, d = b + n, a + n
        tris += [np.column_stack([a, b, c]), np.column_stack([a, c, d])]
    last = first + (rings - 1) * n
    tris.append(np.column_stack([last + j, last + jn, np.full(n, end_pole)]))
    return np.vstack(tris).astype(np.int32)


def box(size, center=(0.0, 0.0, 0.0), name: str = "box") -> Part:
    """Axis-aligned box of edge lengths ``size`` (m) centred on ``center``: 12 triangles."""
    half = np.asarray(size, float) / 2
    corners = np.array([[x, y, z] for z in (-1, 1) for y in (-1, 1) for x in (-1, 1)], float)
    tris = [[0, 2, 1], [1, 2, 3], [4, 5, 6], [5, 7, 6],   # -z, +z
            [0, 1, 4], [1, 5, 4], [2, 6, 3], [3, 6, 7],   # -y, +y
            [0, 4, 2], [2, 4, 6], [1, 3, 5], [3, 7, 5]]   # -x, +x
    return Part(corners * half + np.asarray(center, float), np.array(tris), name)


def rounded_box(size, corner: float, edge: float, name: str = "box") -> Part:
    """Box of ``size`` (m) standing on z = 0, centred on the z axis, rounded edges.

    Vertical edges are rounded with ``corner`` (m); the bottom and top edges with
    about ``edge`` (m), approximated by shrinking the rounded-rectangle section
    uniformly, which keeps every ring star-shaped and the mesh simple.
    """
    sx, sy, sz = (float(s) for s in size)
    section = rounded_rect_section(sx / 2, sy / 2, corner)
    edge = min(edge, 0.45 * sz, 0.45 * min(sx, sy))
    if edge <= 0:  # sharp top and bottom edges: the fillet arcs would be degenerate
        return lathe([[0.0, 0.0], [1.0, 0.0], [1.0, sz], [0.0, sz]], name, section=section)
    k = edge / (0.5 * min(sx, sy))  # relative inset that moves the short sides by `edge`
    a = np.linspace(0.0, np.pi / 2, max(2, int(np.ceil((np.pi / 2) / ARC_STEP))) + 1)
    bottom = np.column_stack([1 - k * (1 - np.sin(a)), edge * (1 - np.cos(a))])
    top = np.column_stack([1 - k * (1 - np.cos(a)), sz - edge + edge * np.sin(a)])
    profile = np.vstack([[0.0, 0.0], bottom, top, [0.0, sz]])
    return lathe(profile, name, section=section)


def swept_tube(path, radius: float, name: str, around: int = 16, tangents=None) -> Part:
    """Tube of ``radius`` (m) swept along an open (M,3) path, with flat end caps.

    ``tangents`` (M,3), if given, orient the rings (e.g. exact end directions so
    an end cap lies flat inside the wall it is sunk into); otherwise finite
    differences of the path. Ring frames are parallel-transported so the tube
    does not twist. The path's radius of curvature must exceed ``radius``
    everywhere, or the inside of a bend folds through itself.
    """
    p = np.asarray(path, float)
    t = np.gradient(p, axis=0) if tangents is None else np.array(tangents, float)
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    seed = np.eye(3)[np.argmin(np.abs(t[0]))]
    normal = np.cross(t[0], seed)
    frames = []
    for ti in t:  # parallel transport: drop the tangential component, renormalise
        normal = normal - (normal @ ti) * ti
        normal /= np.linalg.norm(normal)
        frames.append((normal, np.cross(ti, normal)))
    a = 2 * np.pi * np.arange(around) / around
    c, s = np.cos(a)[:, None], np.sin(a)[:, None]
    rings = [pi + radius * (c * n + s * b) for pi, (n, b) in zip(p, frames)]
    verts = np.vstack([p[:1], *rings, p[-1:]])
    return Part(verts, _tube_triangles(len(p), around, 1, 0, len(verts) - 1), name)


def transformed(part: Part, T: np.ndarray, name: str | None = None) -> Part:
    """``part`` moved by a 4x4 rigid transform ``T`` (proper rotation keeps orientation)."""
    v = part.vertices @ T[:3, :3].T + T[:3, 3]
    return Part(v, part.triangles, part.name if name is None else name)


def scaled(part: Part, scale) -> Part:
    """``part`` scaled per axis about the origin by positive factors (orientation kept)."""
    return Part(part.vertices * np.asarray(scale, float), part.triangles, part.name)


# ------------------------------------------------------ measures and sampling

def part_to_open3d(part: Part):
    """``open3d.t.geometry.TriangleMesh`` of a part: float32 vertices, int32 triangles."""
    import open3d as o3d  # heavy; only the camera, the fingers and tests need it

    mesh = o3d.t.geometry.TriangleMesh()
    mesh.vertex.positions = o3d.core.Tensor(np.ascontiguousarray(part.vertices, np.float32))
    mesh.triangle.indices = o3d.core.Tensor(np.ascontiguousarray(part.triangles, np.int32))
    return mesh


def part_volume(part: Part) -> float:
    """Signed volume (m^3) by the divergence theorem; positive when oriented outward."""
    v0, v1, v2 = (part.vertices[part.triangles[:, k]] for k in range(3))
    return float(np.einsum("ij,ij->", v0, np.cross(v1, v2)) / 6.0)


def shape_volume(parts) -> float:
    """Sum of the part volumes (m^3); the small overlaps where parts are sunk
    into each other are counted twice (a few cm^3 at most)."""
    return sum(part_volume(p) for p in parts)


def signed_distance(parts, points) -> np.ndarray:
    """(N,) signed distance (m) of object-frame points to the union of ``parts``.

    Negative inside. Each part gets its own scene, because open3d's inside test
    counts crossings, which an overlap of two closed parts would break.
    """
    import open3d as o3d

    q = o3d.core.Tensor(np.ascontiguousarray(points, np.float32).reshape(-1, 3))
    dists = []
    for part in parts:
        scene = o3d.t.geometry.RaycastingScene()
        scene.add_triangles(part_to_open3d(part))
        dists.append(scene.compute_signed_distance(q).numpy().astype(np.float64))
    return np.min(dists, axis=0)


def sample_surface(parts, n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """``n`` area-weighted points (m) on the object's outer surface and their unit
    outward normals, both (n,3) in the object frame.

    Points of one part that lie inside another part (where a handle or cap is
    sunk into the body) are not on the union's surface and are drawn again.
    """
    parts = tuple(parts)
    tris = [p.vertices[p.triangles] for p in parts]  # (F,3,3) per part
    normals = [np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]) for t in tris]
    areas = np.concatenate([np.linalg.norm(nm, axis=1) / 2 for nm in normals])
    owner = np.concatenate([np.full(len(t), i) for i, t in enumerate(tris)])
    all_tris = np.concatenate(tris)
    all_normals = np.concatenate(normals) / np.maximum(2 * areas, 1e-300)[:, None]
    got_p, got_n, have = [np.empty((0, 3))], [np.empty((0, 3))], 0
    for rounds in range(101):  # each round keeps most draws; the cap guards a buried part
        if have >= n:
            break
        if rounds == 100:
            raise ValueError(f"sample_surface: only {have} of {n} points lie on the "
                             "union's surface")
        k = rng.choice(len(areas), size=2 * (n - have) + 16, p=areas / areas.sum())
        u, v = rng.random((2, len(k)))
        flip = u + v > 1  # fold the unit square onto the triangle: uniform barycentrics
        u, v = np.where(flip, 1 - u, u), np.where(flip, 1 - v, v)
        t = all_tris[k]
        pts = t[:, 0] + u[:, None] * (t[:, 1] - t[:, 0]) + v[:, None] * (t[:, 2] - t[:, 0])
        keep = _not_inside_other_parts(parts, owner[k], pts)
        got_p.append(pts[keep])
        got_n.append(all_normals[k][keep])
        have += int(keep.sum())
    return np.concatenate(got_p)[:n], np.concatenate(got_n)[:n]


def _not_inside_other_parts(parts, owner: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Mask of points (drawn on part ``owner[i]``) that no other part contains."""
    keep = np.ones(len(pts), bool)
    if len(parts) == 1:
        return keep
    for i, part in enumerate(parts):
        others = owner != i
        if others.any():
            keep[others] &= signed_distance((part,), pts[others]) > -1e-6
    return keep
