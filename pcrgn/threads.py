"""Torch's CPU thread count for one piece of work, restored after it.

Torch's count is global to the process: a network that runs on one thread (to leave the other core
to the simulator) must not leave the rest of the process on one.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import torch


@contextmanager
def torch_threads(count: int) -> Iterator[None]:
    """Run the block on `count` torch threads, then restore the count there was."""
    before = torch.get_num_threads()
    torch.set_num_threads(count)
    try:
        yield
    finally:
        torch.set_num_threads(before)
