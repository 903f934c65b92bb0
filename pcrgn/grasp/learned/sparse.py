"""Sparse 3D convolutions in pure torch, for the grasp network's voxel backbone.

spconv's CPU build has no backward here and MinkowskiEngine is CUDA-only, so the few operators a
ResUNet needs are written out: a submanifold 3x3x3 convolution (outputs only at the input's
active voxels), a 2x2x2 stride-2 convolution down to the parent voxels and its transpose back to
the children. Each is a sum over kernel offsets of (gathered features) @ W_offset, with the
voxel-to-voxel maps found by sorting packed integer keys. On active voxels they equal torch's
dense conv3d / conv_transpose3d over a grid that is zero elsewhere (tested against them).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import torch
from torch import nn

_BITS = 16
_OFFSET = 1 << (_BITS - 1)
"""Coordinates are packed into one int64 key per voxel: batch index, then x, y, z in 16 bits each."""

KERNEL3 = torch.tensor(list(itertools.product((-1, 0, 1), repeat=3)), dtype=torch.long)
"""(27, 3) the 3x3x3 kernel's offsets, in conv3d's weight order."""
KERNEL2 = torch.tensor(list(itertools.product((0, 1), repeat=3)), dtype=torch.long)
"""(8, 3) the 2x2x2 kernel's offsets (child - 2 * parent), in conv3d's weight order."""


def pack(coords: torch.Tensor) -> torch.Tensor:
    """(N, 4) [batch, x, y, z] integer coordinates -> (N,) int64 keys, order-preserving per field."""
    shifted = coords[:, 1:] + _OFFSET
    if (shifted < 0).any() or (shifted >= 1 << _BITS).any():
        raise ValueError(f"voxel coordinates outside +-{_OFFSET}")
    return (coords[:, 0] << (3 * _BITS)) | (shifted[:, 0] << (2 * _BITS)) | (shifted[:, 1] << _BITS) | shifted[:, 2]


@dataclass(eq=False)
class SparseTensor:
    """Features on the active voxels of one level: `coords` (N, 4) [batch, x, y, z] in this level's
    voxel units (unique rows), `features` (N, C). Neighbour maps are cached per level."""

    coords: torch.Tensor
    features: torch.Tensor
    _maps: dict = field(default_factory=dict, repr=False)

    def with_features(self, features: torch.Tensor) -> SparseTensor:
        """The same voxels (and cached maps) with other features."""
        return SparseTensor(self.coords, features, self._maps)

    def neighbours(self) -> list[tuple[torch.Tensor, torch.Tensor]]:
        """Per 3x3x3 offset d: (output rows, input rows) with coords[input] = coords[output] + d."""
        if "k3" not in self._maps:
            keys = pack(self.coords)
            order = torch.argsort(keys)
            ordered = keys[order]
            pairs = []
            for offset in KERNEL3:
                query = self.coords.clone()
                query[:, 1:] += offset
                query_keys = pack(query)
                slot = torch.searchsorted(ordered, query_keys).clamp(max=len(ordered) - 1)
                found = ordered[slot] == query_keys
                pairs.append((torch.nonzero(found).squeeze(1), order[slot[found]]))
            self._maps["k3"] = pairs
        return self._maps["k3"]

    def parents(self) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """(parent coords (M, 4), each voxel's parent row (N,), each voxel's KERNEL2 offset index (N,))."""
        if "down" not in self._maps:
            parent = self.coords.clone()
            parent[:, 1:] = torch.div(parent[:, 1:], 2, rounding_mode="floor")
            unique, row = torch.unique(parent, dim=0, return_inverse=True)
            child = self.coords[:, 1:] - 2 * parent[:, 1:]
            offset = child[:, 0] * 4 + child[:, 1] * 2 + child[:, 2]
            self._maps["down"] = (unique, row, offset)
        return self._maps["down"]


def _kernel_weight(count: int, channels_in: int, channels_out: int) -> nn.Parameter:
    """(count, Cin, Cout) weights with conv3d's default (Kaiming-uniform) scale."""
    bound = 1.0 / math.sqrt(count * channels_in)
    return nn.Parameter(torch.empty(count, channels_in, channels_out).uniform_(-bound, bound))


class SubmanifoldConv3d(nn.Module):
    """3x3x3 convolution evaluated at the input's active voxels only (no bias: a norm follows)."""

    def __init__(self, channels_in: int, channels_out: int):
        super().__init__()
        self.weight = _kernel_weight(27, channels_in, channels_out)

    def forward(self, x: SparseTensor) -> SparseTensor:
        out = x.features.new_zeros(len(x.features), self.weight.shape[2])
        for k, (rows_out, rows_in) in enumerate(x.neighbours()):
            if len(rows_out):
                out = out.index_add(0, rows_out, x.features[rows_in] @ self.weight[k])
        return x.with_features(out)


class DownConv3d(nn.Module):
    """2x2x2 stride-2 convolution onto the parent voxels."""

    def __init__(self, channels_in: int, channels_out: int):
        super().__init__()
        self.weight = _kernel_weight(8, channels_in, channels_out)

    def forward(self, x: SparseTensor) -> SparseTensor:
        coords, row, offset = x.parents()
        per_voxel = torch.bmm(x.features.unsqueeze(1), self.weight[offset]).squeeze(1)
        out = x.features.new_zeros(len(coords), self.weight.shape[2]).index_add(0, row, per_voxel)
        return SparseTensor(coords, out)


class UpConv3d(nn.Module):
    """The transpose of DownConv3d: each child voxel of `fine` from its parent's features in `x`."""

    def __init__(self, channels_in: int, channels_out: int):
        super().__init__()
        self.weight = _kernel_weight(8, channels_in, channels_out)

    def forward(self, x: SparseTensor, fine: SparseTensor) -> SparseTensor:
        coords, row, offset = fine.parents()
        if len(coords) != len(x.coords) or not torch.equal(coords, x.coords):
            raise ValueError("UpConv3d: `x` must hold the parent voxels of `fine`")
        out = torch.bmm(x.features[row].unsqueeze(1), self.weight[offset]).squeeze(1)
        return fine.with_features(out)


class Norm(nn.Module):
    """Batch norm (and ReLU) of a sparse tensor's features."""

    def __init__(self, channels: int, relu: bool = True):
        super().__init__()
        self.norm = nn.BatchNorm1d(channels)
        self.relu = relu

    def forward(self, x: SparseTensor) -> SparseTensor:
        features = self.norm(x.features)
        return x.with_features(torch.relu(features) if self.relu else features)


class ResidualBlock(nn.Module):
    """Two submanifold convolutions with a skip (a 1x1 projection when the width changes)."""

    def __init__(self, channels_in: int, channels_out: int):
        super().__init__()
        self.conv1, self.norm1 = SubmanifoldConv3d(channels_in, channels_out), Norm(channels_out)
        self.conv2, self.norm2 = SubmanifoldConv3d(channels_out, channels_out), Norm(channels_out, relu=False)
        self.project = nn.Linear(channels_in, channels_out, bias=False) if channels_in != channels_out else None

    def forward(self, x: SparseTensor) -> SparseTensor:
        y = self.norm2(self.conv2(self.norm1(self.conv1(x))))
        skip = x.features if self.project is None else self.project(x.features)
        return y.with_features(torch.relu(y.features + skip))
