"""Chamfer distance in torch, batched, for the training loss (no custom kernels).

Definition used everywhere in reconstruction (loss, validation, benchmark):
plain (not squared) Euclidean nearest-neighbour distances, averaged over the
points of each cloud, and the symmetric value is the **mean of the two
directions**: ``CD = (mean_a min_b |a-b| + mean_b min_a |a-b|) / 2``, in the
units of the points. ``perception.metrics.chamfer_distance`` is the *sum* of
the two directions (twice this value); ``perception.metrics.chamfer_directions``
gives both directions in numpy for evaluation.
"""

import torch

EPS = 1e-9  # under the square root: the gradient of |x| at 0 is infinite


def directional(a: "torch.Tensor", b: "torch.Tensor") -> tuple["torch.Tensor", "torch.Tensor"]:
    """Per-cloud mean NN distances (B,) a->b and b->a of (B,N,3) and (B,M,3) clouds.

    The nearest neighbours are found without autograd and the distances then
    recomputed on the matched pairs only: the same (sub)gradient as a min over
    the (B,N,M) matrix, without back-propagating through that matrix (~10x
    faster on CPU).
    """
    with torch.no_grad():
        nearest_in_b = _nearest(a, b)  # (B,N)
        nearest_in_a = _nearest(b, a)  # (B,M)
    a_to_b = _distance(a, _gather(b, nearest_in_b)).mean(dim=1)
    b_to_a = _distance(b, _gather(a, nearest_in_a)).mean(dim=1)
    return a_to_b, b_to_a


def _nearest(p: "torch.Tensor", q: "torch.Tensor") -> "torch.Tensor":
    """(B,N) index of the nearest q point for every p point.

    |q|^2 - 2 p.q ranks the q points like |p - q|^2 (|p|^2 is constant per row),
    computed as one fused batched matmul; ``min(dim=2)`` over contiguous rows is
    several times faster on CPU than ``argmin`` or a reduction over dim 1.
    """
    rank = torch.baddbmm((q * q).sum(-1).unsqueeze(1), p, q.transpose(1, 2), alpha=-2)
    return rank.min(dim=2).indices


def _gather(points: "torch.Tensor", index: "torch.Tensor") -> "torch.Tensor":
    """points[b, index[b, i]] for (B,M,3) points and (B,N) indices -> (B,N,3)."""
    return torch.gather(points, 1, index.unsqueeze(-1).expand(-1, -1, 3))


def _distance(p: "torch.Tensor", q: "torch.Tensor") -> "torch.Tensor":
    return (((p - q) ** 2).sum(-1) + EPS).sqrt()


def chamfer(a: "torch.Tensor", b: "torch.Tensor") -> "torch.Tensor":
    """(B,) symmetric Chamfer distance, mean of both directions (point units)."""
    a_to_b, b_to_a = directional(a, b)
    return 0.5 * (a_to_b + b_to_a)
