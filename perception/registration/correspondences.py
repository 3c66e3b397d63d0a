"""Correspondences between scene points and a dense model.

All functions work with the scene already expressed in the model frame (the
current pose estimate applied), so "distance" means point units in that frame.
"""

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

NORMAL_NEIGHBOURS = 10  # model points per local plane fit: enough for a stable
                        # normal on a 1k-point model, few enough to stay local


@dataclass
class ModelIndex:
    """A model cloud with its KD-tree, local normals and sampling spacing."""

    points: np.ndarray
    tree: cKDTree
    normals: np.ndarray
    spacing: float  # median distance between neighbouring model points

    @classmethod
    def build(cls, points: np.ndarray) -> "ModelIndex":
        tree = cKDTree(points)
        k = min(NORMAL_NEIGHBOURS, len(points))
        dist, idx = tree.query(points, k=k)
        spacing = float(np.median(dist[:, 1])) if k > 1 else 0.0
        return cls(points, tree, _plane_normals(points[idx]), spacing)


def _plane_normals(neighbourhoods: np.ndarray) -> np.ndarray:
    """(N,3) unit normals of the least-squares planes through (N,k,3) point sets."""
    centred = neighbourhoods - neighbourhoods.mean(axis=1, keepdims=True)
    cov = np.einsum("nki,nkj->nij", centred, centred)
    _, vecs = np.linalg.eigh(cov)
    return vecs[:, :, 0]  # eigenvector of the smallest eigenvalue


@dataclass
class Correspondences:
    """Matched pairs: ``scene[scene_idx]`` <-> ``model_points`` (model frame)."""

    scene_idx: np.ndarray
    model_idx: np.ndarray
    model_points: np.ndarray
    distances: np.ndarray
    normals: np.ndarray | None = None  # unit surface normals at model_points, if known


def best_buddies(scene_in_model: np.ndarray, model: ModelIndex) -> Correspondences:
    """Best-Buddies Pairs: scene and model points that are each other's nearest.

    Mutual nearest neighbours reject the model points no scene point explains
    (sparse or partial scenes) and scene points whose nearest model point prefers
    another scene point (outliers, duplicates), without any distance threshold.
    """
    dist, nearest_model = model.tree.query(scene_in_model)
    hit = np.unique(nearest_model)
    back = _nearest(scene_in_model, model.points[hit])
    nearest_scene = np.full(len(model.points), -1)
    nearest_scene[hit] = back
    mutual = nearest_scene[nearest_model] == np.arange(len(scene_in_model))
    s_idx = np.flatnonzero(mutual)
    m_idx = nearest_model[s_idx]
    return Correspondences(s_idx, m_idx, model.points[m_idx], dist[s_idx])


BRUTE_FORCE_LIMIT = 65_536  # below this many point pairs a distance matrix beats
                            # building a KD-tree of the moving scene every iteration


def _nearest(points: np.ndarray, queries: np.ndarray) -> np.ndarray:
    """Index of the nearest of ``points`` for each query point."""
    if len(points) * len(queries) <= BRUTE_FORCE_LIMIT:
        d2 = ((queries[:, None, :] - points[None, :, :]) ** 2).sum(axis=2)
        return np.argmin(d2, axis=1)
    return cKDTree(points).query(queries)[1]


def project_to_surface(pairs: Correspondences, scene_in_model: np.ndarray,
                       model: ModelIndex) -> Correspondences:
    """Replace each matched model point by the foot of the scene point on its
    local tangent plane, at most one model spacing from the model point.

    Scene points are sampled independently of the model points, so a model
    vertex is on average half a spacing away from the true counterpart; the
    tangent-plane foot removes that sampling offset along the surface, which is
    what limits point-to-point accuracy on sparse scenes. The clamp keeps the foot
    within the patch the plane was fitted to.
    """
    q = scene_in_model[pairs.scene_idx]
    p, n = pairs.model_points, model.normals[pairs.model_idx]
    along = q - p - ((q - p) * n).sum(axis=1, keepdims=True) * n
    length = np.linalg.norm(along, axis=1, keepdims=True)
    limit = np.minimum(1.0, model.spacing / np.maximum(length, 1e-300))
    foot = p + along * limit
    dist = np.linalg.norm(q - foot, axis=1)
    return Correspondences(pairs.scene_idx, pairs.model_idx, foot, dist, n)


MLS_NEIGHBOURS = 8        # model points in each moving-least-squares plane
MLS_WIDTH_SPACINGS = 1.5  # Gaussian weight width in model spacings


def project_to_mls_surface(pairs: Correspondences, scene_in_model: np.ndarray,
                           model: ModelIndex) -> Correspondences:
    """Replace each matched model point by the scene point's foot on a
    moving-least-squares plane fitted to the model points around it.

    The plane is fitted around the scene point itself (Gaussian weights), so it
    follows the surface between model samples better than the tangent plane of
    the single nearest vertex.
    """
    q = scene_in_model[pairs.scene_idx]
    k = min(MLS_NEIGHBOURS, len(model.points))
    dist, idx = model.tree.query(q, k=k)
    h = MLS_WIDTH_SPACINGS * max(model.spacing, 1e-12)
    w = np.exp(-((dist - dist[:, :1]) / h) ** 2)  # relative to the nearest: never all ~0
    w /= w.sum(axis=1, keepdims=True)
    centre = np.einsum("nk,nki->ni", w, model.points[idx])
    normal = _mls_normals(model.points[idx], centre, w)
    foot = q - ((q - centre) * normal).sum(axis=1, keepdims=True) * normal
    return Correspondences(pairs.scene_idx, pairs.model_idx, foot,
                           np.linalg.norm(q - foot, axis=1), normal)


def _mls_normals(nbrs: np.ndarray, centre: np.ndarray, w: np.ndarray) -> np.ndarray:
    """(N,3) normals of weighted planes through (N,k,3) neighbourhoods."""
    centred = nbrs - centre[:, None, :]
    cov = np.einsum("nk,nki,nkj->nij", w, centred, centred)
    return np.linalg.eigh(cov)[1][:, :, 0]  # eigenvector of the smallest eigenvalue


QUADRIC_NEIGHBOURS = 12  # a quadric has 6 coefficients: twice as many points keep
                         # the fit well posed on a 1k-point model


def project_to_quadric_surface(pairs: Correspondences, scene_in_model: np.ndarray,
                               model: ModelIndex) -> Correspondences:
    """Like :func:`project_to_mls_surface`, with a weighted quadric height field
    h(u, v) over the MLS plane instead of the plane itself.

    A plane through the neighbours' centroid lies inside a convex patch by about
    r^2 kappa / 2 (about 1-2% of the object radius here), which biases scale
    estimates upwards; the quadric follows the curvature and removes that bias.
    """
    q = scene_in_model[pairs.scene_idx]
    k = min(QUADRIC_NEIGHBOURS, len(model.points))
    dist, idx = model.tree.query(q, k=k)
    h = MLS_WIDTH_SPACINGS * max(model.spacing, 1e-12)
    w = np.exp(-((dist - dist[:, :1]) / h) ** 2)
    w /= w.sum(axis=1, keepdims=True)
    nbrs = model.points[idx]
    centre = np.einsum("nk,nki->ni", w, nbrs)
    centred = nbrs - centre[:, None, :]
    frame = np.linalg.eigh(np.einsum("nk,nki,nkj->nij", w, centred, centred))[1]
    local = np.einsum("nki,nij->nkj", centred, frame)  # (height, u, v) per neighbour
    coef = _fit_height(local[..., 1], local[..., 2], local[..., 0], w)
    ql = np.einsum("ni,nij->nj", q - centre, frame)
    u, v = ql[:, 1], ql[:, 2]
    height = (coef * _quad_terms(u, v)).sum(axis=1)
    grad_u = 2 * coef[:, 0] * u + coef[:, 1] * v + coef[:, 3]
    grad_v = coef[:, 1] * u + 2 * coef[:, 2] * v + coef[:, 4]
    foot = centre + np.einsum("nj,nij->ni", np.stack([height, u, v], axis=1), frame)
    n_local = np.stack([np.ones_like(u), -grad_u, -grad_v], axis=1)
    normal = np.einsum("nj,nij->ni", n_local, frame)
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    return Correspondences(pairs.scene_idx, pairs.model_idx, foot,
                           np.linalg.norm(q - foot, axis=1), normal)


def _quad_terms(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    return np.stack([u * u, u * v, v * v, u, v, np.ones_like(u)], axis=-1)


def _fit_height(u, v, height, w, ridge: float = 1e-9) -> np.ndarray:
    """(N,6) weighted least-squares coefficients of h = a u^2 + b uv + c v^2 + d u + e v + f."""
    A = _quad_terms(u, v)                                    # (N,k,6)
    AtA = np.einsum("nk,nki,nkj->nij", w, A, A)
    AtA += ridge * np.eye(6)
    Atb = np.einsum("nk,nki,nk->ni", w, A, height)
    return np.linalg.solve(AtA, Atb[..., None])[..., 0]
