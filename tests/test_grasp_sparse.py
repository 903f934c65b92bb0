"""The sparse operators against torch's dense convolutions on a grid that is zero off the active voxels."""

import pytest
import torch

from pcrgn.grasp.learned.sparse import DownConv3d, SparseTensor, SubmanifoldConv3d, UpConv3d, pack

SIZE, CIN, COUT = 8, 3, 5


def random_sparse(generator: torch.Generator, batches: int = 2, count: int = 60) -> SparseTensor:
    """Unique random voxels in [-4, 4)^3 (negative coordinates included) of `batches` samples."""
    rows = []
    for b in range(batches):
        cells = torch.randperm(SIZE**3, generator=generator)[:count]
        xyz = torch.stack([cells // SIZE**2, (cells // SIZE) % SIZE, cells % SIZE], dim=1) - SIZE // 2
        rows.append(torch.cat([torch.full((count, 1), b), xyz], dim=1))
    coords = torch.cat(rows)
    return SparseTensor(coords, torch.randn(len(coords), CIN, generator=generator, dtype=torch.float64))


def dense(x: SparseTensor, shift: int, size: int) -> torch.Tensor:
    """(B, C, size, size, size) grid of x's features at coords + shift, zero elsewhere."""
    grid = torch.zeros(int(x.coords[:, 0].max()) + 1, x.features.shape[1], size, size, size, dtype=x.features.dtype)
    b, i, j, k = (x.coords + torch.tensor([0, shift, shift, shift])).T
    grid[b, :, i, j, k] = x.features
    return grid


def at(grid: torch.Tensor, coords: torch.Tensor, shift: int) -> torch.Tensor:
    b, i, j, k = (coords + torch.tensor([0, shift, shift, shift])).T
    return grid[b, :, i, j, k]


@pytest.fixture
def generator():
    return torch.Generator().manual_seed(3)


def test_submanifold_conv_equals_dense_conv_at_active_voxels(generator):
    x = random_sparse(generator)
    conv = SubmanifoldConv3d(CIN, COUT).double()
    weight = conv.weight.detach().reshape(3, 3, 3, CIN, COUT).permute(4, 3, 0, 1, 2)
    expected = at(torch.nn.functional.conv3d(dense(x, 4, SIZE), weight, padding=1), x.coords, 4)
    assert torch.allclose(conv(x).features, expected)


def test_down_and_up_convs_equal_dense_stride_two_convs(generator):
    x = random_sparse(generator)
    down, up = DownConv3d(CIN, COUT).double(), UpConv3d(COUT, CIN).double()
    coarse = down(x)
    weight = down.weight.detach().reshape(2, 2, 2, CIN, COUT).permute(4, 3, 0, 1, 2)
    reference = torch.nn.functional.conv3d(dense(x, 4, SIZE), weight, stride=2)
    assert torch.allclose(coarse.features, at(reference, coarse.coords, 2))
    assert len(torch.unique(coarse.coords, dim=0)) == len(coarse.coords) < len(x.coords)
    fine = up(coarse, x)
    weight_t = up.weight.detach().reshape(2, 2, 2, COUT, CIN).permute(3, 4, 0, 1, 2)
    reference_t = torch.nn.functional.conv_transpose3d(dense(coarse, 2, SIZE // 2), weight_t, stride=2)
    assert torch.equal(fine.coords, x.coords)
    assert torch.allclose(fine.features, at(reference_t, x.coords, 4))


def test_gradients_flow_and_batches_stay_apart(generator):
    """A voxel's output does not depend on another sample's voxels, and the weights get gradients."""
    x = random_sparse(generator)
    conv = SubmanifoldConv3d(CIN, COUT).double()
    first = x.coords[:, 0] == 0
    alone = SparseTensor(x.coords[first], x.features[first])
    assert torch.allclose(conv(x).features[first], conv(alone).features)
    conv(x).features.sum().backward()
    assert conv.weight.grad is not None and conv.weight.grad.abs().sum() > 0


def test_pack_refuses_coordinates_out_of_range():
    with pytest.raises(ValueError, match="outside"):
        pack(torch.tensor([[0, 40000, 0, 0]]))
