"""Which next touch would tell the pose hypotheses apart (for the explore phase).

For a candidate touch line (an approach ray: origin and direction, scene frame),
each hypothesis predicts where the finger would first meet the model: the
nearest model point, along the ray, within ``contact_radius`` of it. A line whose
predicted contacts spread widely across the hypotheses, or that hits the object
under some hypotheses and misses it under others, separates them; one where
they all agree teaches nothing about which is right. A camera view is a bundle
of such lines: score its rays and sum.
"""

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from core.transforms import apply
from perception.metrics import model_diameter

from .result import Hypothesis

CONTACT_RADIUS_SPACINGS = 1.5  # a model point within 1.5 model spacings of the line
                               # counts as on it: the cloud has gaps of ~1 spacing, so
                               # a smaller radius lets rays slip through the surface
LINE_BATCH_ELEMENTS = 4_000_000  # lines x model points x hypotheses per batch (~100 MB of float64 x3)


@dataclass
class TouchDisagreement:
    """Per candidate line (arrays of length L, scene units).

    ``spread``: RMS distance of the predicted contacts from their mean, over the
    hypotheses that hit. ``hit_fraction``: share of hypotheses under which the
    line hits the object. ``score``: ``spread`` plus, for a line that hits under
    some and misses under others, ``min(hit, miss share) x model diameter`` (a hit
    against a miss tells them apart at least as well as contacts a diameter apart).
    """

    spread: np.ndarray
    hit_fraction: np.ndarray
    score: np.ndarray
    contacts: np.ndarray  # (H, L, 3) predicted contact points, NaN where missed


def predicted_contacts(model: np.ndarray, hypothesis: Hypothesis, origins: np.ndarray,
                       directions: np.ndarray, radius: float) -> np.ndarray:
    """(L,3) first contact of each line with the model placed by ``hypothesis``."""
    points = apply(hypothesis.T, model * hypothesis.scale)
    u = directions / np.linalg.norm(directions, axis=1, keepdims=True)
    rel = points[None, :, :] - origins[:, None, :]                  # (L, N, 3)
    along = np.einsum("lnk,lk->ln", rel, u)
    off = np.linalg.norm(rel - along[..., None] * u[:, None, :], axis=2)
    depth = np.where((off <= radius) & (along > 0.0), along, np.inf)
    first = depth[np.arange(len(u)), np.argmin(depth, axis=1)]
    hit = np.isfinite(first)
    contact = origins + np.where(hit, first, 0.0)[:, None] * u
    return np.where(hit[:, None], contact, np.nan)


def contact_radius_of(model: np.ndarray) -> float:
    """The default contact radius: 1.5 model spacings (median nearest-neighbour distance)."""
    dist, _ = cKDTree(model).query(model, k=2)
    return CONTACT_RADIUS_SPACINGS * float(np.median(dist[:, 1]))


def touch_disagreement(model: np.ndarray, hypotheses: list[Hypothesis], origins,
                       directions, contact_radius: float | None = None,
                       diameter: float | None = None) -> TouchDisagreement:
    """How strongly each candidate touch line would separate ``hypotheses``.

    ``model`` is the registered (unscaled) model cloud; ``origins``/``directions``
    (L,3) in the scene frame. ``contact_radius`` defaults to 1.5 model spacings,
    ``diameter`` to the model's (pass both when scoring many batches of lines).
    """
    origins, directions = np.atleast_2d(origins).astype(float), np.atleast_2d(directions)
    if contact_radius is None:
        contact_radius = contact_radius_of(model)
    contacts = np.stack([predicted_contacts(model, h, origins, directions, contact_radius)
                         for h in hypotheses])
    hit = np.isfinite(contacts[..., 0])                               # (H, L)
    hit_fraction = hit.mean(axis=0)
    spread = np.zeros(len(origins))
    for k in range(len(origins)):
        c = contacts[hit[:, k], k]
        if len(c) > 1:
            spread[k] = float(np.sqrt(((c - c.mean(axis=0)) ** 2).sum(axis=1).mean()))
    diameter = model_diameter(model) if diameter is None else diameter
    split = np.minimum(hit_fraction, 1.0 - hit_fraction) * diameter
    return TouchDisagreement(spread, hit_fraction, spread + split, contacts)


def touch_information(model: np.ndarray, hypotheses: list[Hypothesis], origins, directions,
                      scene: np.ndarray, contact_radius: float | None = None) -> np.ndarray:
    """(L,) how much a touch along each line would settle an ambiguous registration (scene units).

    The hypotheses' disagreement (``touch_disagreement(...).score``) plus, where the best
    hypothesis predicts a contact, that contact's distance from the nearest observed
    ``scene`` point: an ambiguity with one hypothesis (a free motion, a strip, too few
    points) leaves no disagreement to score, and a contact away from everything seen is
    what pins such a motion down. A line that misses under the best hypothesis scores its
    disagreement only. Lines are scored in batches (memory: lines x model points).
    """
    origins, directions = np.atleast_2d(origins).astype(float), np.atleast_2d(directions).astype(float)
    radius = contact_radius_of(model) if contact_radius is None else contact_radius
    diameter = model_diameter(model)
    tree = cKDTree(np.asarray(scene, float)) if len(scene) else None
    batch = max(1, LINE_BATCH_ELEMENTS // (len(model) * max(1, len(hypotheses))))
    out = np.zeros(len(origins))
    for start in range(0, len(origins), batch):
        part = slice(start, start + batch)
        d = touch_disagreement(model, hypotheses, origins[part], directions[part], radius, diameter)
        best = d.contacts[0]
        hit = np.isfinite(best[:, 0])
        novelty = np.zeros(len(best))
        if hit.any() and tree is not None:
            novelty[hit] = tree.query(best[hit])[0]
        out[part] = d.score + novelty
    return out
