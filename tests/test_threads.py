"""`torch_threads`: a block's torch thread count, restored after it, even when it raises."""

from __future__ import annotations

import pytest
import torch

from pcrgn.threads import torch_threads


def test_the_thread_count_is_set_for_the_block_and_restored_after() -> None:
    before = torch.get_num_threads()
    other = 1 if before != 1 else 2
    with torch_threads(other):
        assert torch.get_num_threads() == other
    assert torch.get_num_threads() == before
    with pytest.raises(RuntimeError, match="inside"), torch_threads(other):
        raise RuntimeError("inside the block")
    assert torch.get_num_threads() == before
