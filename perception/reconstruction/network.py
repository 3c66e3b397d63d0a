"""The completion network: PointNet + self-attention encoder, coarse-to-fine decoder.

All coordinates are in the normalised canonical frame (``canonical.py``).

Encoder (the seed's architecture): shared 1x1 convolutions 3 -> 64 -> 64 -> 128
-> 1024 over the input points, max-pooled to a 1024-d global feature; a
self-attention layer over the 128-d point features (before the last widening
convolution), max-pooled to 128-d, joins the global feature, and so does a
small learned embedding of the category (one network for all categories).

Decoder: coarse-to-fine (PCN-style). A fully connected head regresses a coarse
cloud (``coarse_points``); a folding step then places ``fold`` points on a small
2-D grid patch around every coarse point, offset by a shared MLP of (feature,
coarse point, grid position), giving ``coarse_points * fold`` dense points.
Why: a pure FC head to 2048 points would need ~6 M weights in its last layer
(a 25 MB checkpoint); pure folding from one grid learns slowly on thin parts
(handles, stems); the coarse head places the parts, the folding densifies them.
"""

from dataclasses import asdict, dataclass
from itertools import pairwise

import torch
from torch import nn

ARCH = "pointnet-sa-coarse2fine-v1"  # bump when the module layout changes


@dataclass(frozen=True)
class NetConfig:
    """Hyper-parameters a checkpoint must match (see ``checkpoint.py``)."""

    categories: tuple[str, ...]
    input_points: int = 384          # inputs are resampled to this many points
    coarse_points: int = 256
    fold: int = 8                    # dense points per coarse point (2 x 4 grid)
    grid_half: float = 0.05          # half-size of the folding grid, normalised units
    embed_dim: int = 16              # category embedding
    attn_dim: int = 64               # query/key width of the self-attention
    fold_hidden: int = 128
    arch: str = ARCH

    @property
    def dense_points(self) -> int:
        return self.coarse_points * self.fold

    def to_dict(self) -> dict:
        d = asdict(self)
        d["categories"] = list(self.categories)
        return d


class PointSelfAttention(nn.Module):
    """Single-head scaled dot-product self-attention over (B,C,N) point features, residual."""

    def __init__(self, channels: int, key_dim: int):
        super().__init__()
        self.q = nn.Conv1d(channels, key_dim, 1, bias=False)
        self.k = nn.Conv1d(channels, key_dim, 1, bias=False)
        self.v = nn.Conv1d(channels, channels, 1)
        self.scale = key_dim ** -0.5
        self.gamma = nn.Parameter(torch.zeros(1))  # starts as identity: PointNet first, then attention

    def forward(self, f: torch.Tensor) -> torch.Tensor:
        q, k, v = self.q(f), self.k(f), self.v(f)
        weights = torch.softmax(q.transpose(1, 2) @ k * self.scale, dim=-1)  # (B,N,N)
        return f + self.gamma * (v @ weights.transpose(1, 2))


class Encoder(nn.Module):
    """(B,N,3) points -> (B, 1024 + 128) feature, invariant to the order of the points."""

    def __init__(self, cfg: NetConfig):
        super().__init__()
        widths = (3, 64, 64, 128)
        layers = []
        for c_in, c_out in pairwise(widths):
            layers += [nn.Conv1d(c_in, c_out, 1), nn.BatchNorm1d(c_out), nn.ReLU()]
        self.local = nn.Sequential(*layers)
        self.widen = nn.Sequential(nn.Conv1d(128, 1024, 1), nn.BatchNorm1d(1024))
        self.attention = PointSelfAttention(128, cfg.attn_dim)

    out_dim = 1024 + 128

    def forward(self, points: torch.Tensor) -> torch.Tensor:
        f = self.local(points.transpose(1, 2))             # (B,128,N)
        pooled = self.widen(f).max(dim=2).values           # (B,1024)
        attended = self.attention(f).max(dim=2).values     # (B,128)
        return torch.cat([pooled, attended], dim=1)


class Decoder(nn.Module):
    """(B,F) feature -> coarse (B,Nc,3) and dense (B,Nc*fold,3) clouds."""

    def __init__(self, cfg: NetConfig, feature_dim: int):
        super().__init__()
        self.cfg = cfg
        self.coarse = nn.Sequential(nn.Linear(feature_dim, 512), nn.ReLU(),
                                    nn.Linear(512, 512), nn.ReLU(),
                                    nn.Linear(512, 3 * cfg.coarse_points))
        h = cfg.fold_hidden
        # First folding layer split by input (feature, coarse xyz, grid uv): its sum
        # equals one linear layer on the concatenation, without repeating the
        # feature for every dense point.
        self.fold_feature = nn.Linear(feature_dim, h)
        self.fold_xyz = nn.Linear(3, h, bias=False)
        self.fold_uv = nn.Linear(2, h, bias=False)
        self.fold_mlp = nn.Sequential(nn.ReLU(), nn.Linear(h, h // 2), nn.ReLU(), nn.Linear(h // 2, 3))
        u = torch.linspace(-cfg.grid_half, cfg.grid_half, 2)
        v = torch.linspace(-cfg.grid_half, cfg.grid_half, cfg.fold // 2)
        self.register_buffer("grid", torch.cartesian_prod(u, v), persistent=False)  # (fold,2)

    def forward(self, feature: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        b = feature.shape[0]
        coarse = self.coarse(feature).view(b, self.cfg.coarse_points, 3)
        h = (self.fold_feature(feature)[:, None, None, :]
             + self.fold_xyz(coarse)[:, :, None, :]
             + self.fold_uv(self.grid)[None, None, :, :])          # (B,Nc,fold,h)
        dense = coarse[:, :, None, :] + self.fold_mlp(h)
        return coarse, dense.reshape(b, -1, 3)


class CompletionNet(nn.Module):
    """(B,N,3) normalised partial cloud + (B,) category index -> (coarse, dense) clouds."""

    def __init__(self, cfg: NetConfig):
        super().__init__()
        self.cfg = cfg
        self.encoder = Encoder(cfg)
        self.embedding = nn.Embedding(len(cfg.categories), cfg.embed_dim)
        self.decoder = Decoder(cfg, Encoder.out_dim + cfg.embed_dim)

    def forward(self, points: torch.Tensor, category: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        feature = torch.cat([self.encoder(points), self.embedding(category)], dim=1)
        return self.decoder(feature)

    def category_index(self, category: str) -> int:
        return self.cfg.categories.index(category)
