"""The GSNet-style grasp network on the target's points (paper 4.3, after Wang et al. 2021).

Input: N points of the target (farthest-point sampled), centred on their centroid, world axes
(z up); coordinates only, as GSNet, so a single head view and the fused hand views go in alike
(no per-view normals needed). A small sparse ResUNet over 4 voxel levels gives each point a feature,
concatenated with the global feature (the max over the coarsest voxels). From there, GSNet's
heads:
- graspness: per point, the quality-graspness of eq. (3) (0..1);
- approach: per seed point, a score for each of the V template views (the view's mean grasp
  score, normalised per seed);
- crop: the points in a cylinder along the chosen approach, in that approach's frame, pooled,
  then a score (score / 50) and a width (/ 0.1 m) for each of the A angles x D depths.
"""

from __future__ import annotations

import itertools
from dataclasses import asdict, dataclass

import torch
from torch import nn

from pcrgn.grasp.labels.grid import GSNET_ANGLES, GSNET_DEPTHS, GSNET_VIEWS
from pcrgn.grasp.learned.sparse import DownConv3d, Norm, ResidualBlock, SparseTensor, SubmanifoldConv3d, UpConv3d

INPUT_FEATURES = 2
"""Per point: 1 and the height above the centroid in decimetres (where gravity is)."""
INPUTS = ("target", "scene")
SCORE_SCALE = 50.0
"""The heads predict score / SCORE_SCALE: the benchmark's 0..50 on 0..1."""
WIDTH_SCALE = 0.1
"""And width / WIDTH_SCALE: the gripper's opening on 0..1."""


@dataclass(frozen=True)
class GraspNetConfig:
    """The network's shape and the grid it predicts over (the labels' grid)."""

    points: int = 1024
    """Target points fed to the network (FPS)."""
    voxel: float = 0.004
    """m: the finest voxel; the levels are 1, 2, 4 and 8 voxels."""
    widths: tuple[int, ...] = (32, 48, 64, 96)
    """Channels per level of the encoder (the decoder mirrors them)."""
    feature: int = 64
    """Per-point feature width after the global feature is mixed in."""
    seeds: int = 64
    """Seed points at which grasps are predicted (FPS among the graspable points)."""
    views: int = GSNET_VIEWS
    angles: int = GSNET_ANGLES
    depths: tuple[float, ...] = GSNET_DEPTHS
    cylinder_radius: float = 0.05
    cylinder_min: float = -0.02
    cylinder_max: float = 0.04
    """The crop along the approach x (m, behind and beyond the seed) and its radius, GSNet's."""
    cylinder_points: int = 16
    input: str = "target"
    """What the network is fed: "target", FPS of the segmented target's points (the paper's), or
    "scene", GSNet's random sample of the target and the scene around it (the ablation)."""

    def __post_init__(self):
        if self.points < 8 or self.seeds < 1 or self.cylinder_points < 1 or len(self.widths) < 2:
            raise ValueError(f"GraspNetConfig out of range: {self}")
        if self.input not in INPUTS:
            raise ValueError(f"unknown network input {self.input!r}; known: {', '.join(INPUTS)}")

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> GraspNetConfig:
        return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in data.items()})


def point_features(points: torch.Tensor) -> torch.Tensor:
    """(B, N, INPUT_FEATURES) of centred points."""
    return torch.cat([torch.ones_like(points[..., :1]), points[..., 2:3] * 10.0], dim=-1)


def voxelise(points: torch.Tensor, features: torch.Tensor, voxel: float) -> tuple[SparseTensor, torch.Tensor]:
    """The batch's points as voxels (mean feature per voxel) and each point's voxel row (B * N,)."""
    batch, count = points.shape[:2]
    cells = torch.floor(points.reshape(-1, 3) / voxel).long()
    index = torch.arange(batch).repeat_interleave(count).unsqueeze(1)
    coords, row = torch.unique(torch.cat([index, cells], dim=1), dim=0, return_inverse=True)
    flat = features.reshape(-1, features.shape[-1])
    summed = flat.new_zeros(len(coords), flat.shape[1]).index_add(0, row, flat)
    counts = torch.bincount(row, minlength=len(coords)).clamp(min=1).unsqueeze(1)
    return SparseTensor(coords, summed / counts), row


class Backbone(nn.Module):
    """A 4-level sparse ResUNet: per-point features and the global feature."""

    def __init__(self, config: GraspNetConfig):
        super().__init__()
        w = config.widths
        self.voxel = config.voxel
        self.stem = SubmanifoldConv3d(INPUT_FEATURES, w[0])
        self.stem_norm = Norm(w[0])
        self.stem_block = ResidualBlock(w[0], w[0])
        self.down = nn.ModuleList(DownConv3d(a, b) for a, b in itertools.pairwise(w))
        self.down_norm = nn.ModuleList(Norm(b) for b in w[1:])
        self.down_block = nn.ModuleList(ResidualBlock(b, b) for b in w[1:])
        self.up = nn.ModuleList(UpConv3d(b, a) for a, b in itertools.pairwise(w))
        self.up_norm = nn.ModuleList(Norm(a) for a in w[:-1])
        self.up_block = nn.ModuleList(ResidualBlock(2 * a, a) for a in w[:-1])
        self.mix = _mlp(w[0] + w[-1], config.feature, config.feature)

    def forward(self, points: torch.Tensor) -> torch.Tensor:
        """(B, N, feature) per-point features of (B, N, 3) centred points."""
        batch, count = points.shape[:2]
        x, row = voxelise(points, point_features(points), self.voxel)
        x = self.stem_block(self.stem_norm(self.stem(x)))
        skips = [x]
        for down, norm, block in zip(self.down, self.down_norm, self.down_block):
            x = block(norm(down(x)))
            skips.append(x)
        coarse = x
        for level in reversed(range(len(self.up))):
            fine = skips[level]
            x = self.up_norm[level](self.up[level](x, fine))
            x = self.up_block[level](fine.with_features(torch.cat([x.features, fine.features], dim=1)))
        local = x.features[row].reshape(batch, count, -1)
        pooled = torch.full((batch, coarse.features.shape[1]), -torch.inf, dtype=local.dtype)
        pooled = pooled.scatter_reduce(
            0, coarse.coords[:, :1].expand_as(coarse.features), coarse.features, reduce="amax", include_self=True
        )
        return self.mix(torch.cat([local, pooled.unsqueeze(1).expand(-1, count, -1)], dim=-1))


def _mlp(*sizes: int) -> nn.Sequential:
    layers: list[nn.Module] = []
    for a, b in itertools.pairwise(sizes[:-1]):
        layers += [nn.Linear(a, b), nn.ReLU()]
    return nn.Sequential(*layers, nn.Linear(sizes[-2], sizes[-1]))


def cylinder_group(
    points: torch.Tensor, features: torch.Tensor, seeds: torch.Tensor, frames: torch.Tensor, config: GraspNetConfig
) -> torch.Tensor:
    """(B, M, K, 3 + F): for each seed, the K points nearest it inside its crop cylinder (the seed
    itself where fewer), in the approach frame (x approach) scaled by the radius, with their features.

    points (B, N, 3), features (B, N, F), seeds (B, M) point indices, frames (B, M, 3, 3) columns
    approach, closing, height."""
    centres = torch.gather(points, 1, seeds.unsqueeze(-1).expand(-1, -1, 3))
    local = torch.einsum("bmnj,bmjk->bmnk", points.unsqueeze(1) - centres.unsqueeze(2), frames)
    inside = (
        (local[..., 0] >= config.cylinder_min)
        & (local[..., 0] <= config.cylinder_max)
        & (local[..., 1] ** 2 + local[..., 2] ** 2 <= config.cylinder_radius**2)
    )
    distance = torch.where(inside, local.norm(dim=-1), torch.inf)
    k = min(config.cylinder_points, points.shape[1])
    nearest, order = torch.topk(distance, k, dim=-1, largest=False)
    order = torch.where(torch.isfinite(nearest), order, seeds.unsqueeze(-1))  # the seed is always inside
    grouped = torch.gather(local, 2, order.unsqueeze(-1).expand(-1, -1, -1, 3)) / config.cylinder_radius
    batch = torch.arange(points.shape[0]).view(-1, 1, 1)
    return torch.cat([grouped, features[batch, order]], dim=-1)


class GraspNetwork(nn.Module):
    """Backbone and GSNet's three heads; see the module docstring."""

    def __init__(self, config: GraspNetConfig = GraspNetConfig()):
        super().__init__()
        self.config = config
        f = config.feature
        self.backbone = Backbone(config)
        self.graspness = _mlp(f, f, 1)
        self.approach = _mlp(f, f, config.views)
        self.crop_points = _mlp(f + 3, 64, 128)
        self.crop = _mlp(128, 128, 2 * config.angles * len(config.depths))

    def forward(self, points: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(B, N, F) point features and (B, N) predicted graspness of (B, N, 3) centred points."""
        features = self.backbone(points)
        return features, self.graspness(features).squeeze(-1)

    def views(self, features: torch.Tensor, seeds: torch.Tensor) -> torch.Tensor:
        """(B, M, V) approach view scores of the seeds."""
        return self.approach(torch.gather(features, 1, seeds.unsqueeze(-1).expand(-1, -1, features.shape[-1])))

    def grasps(
        self, points: torch.Tensor, features: torch.Tensor, seeds: torch.Tensor, frames: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """(B, M, A, D) scores (/ 50) and widths (/ 0.1 m) in the seeds' approach frames."""
        grouped = cylinder_group(points, features, seeds, frames, self.config)
        pooled = self.crop_points(grouped).amax(dim=2)
        out = self.crop(pooled).reshape(*seeds.shape, 2, self.config.angles, len(self.config.depths))
        return out[:, :, 0], out[:, :, 1]
