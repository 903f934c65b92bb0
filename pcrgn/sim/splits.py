"""Scene splits, as MRGNC: 80 scenes for training and validation, 20 held out for the test.

Any other non-negative seed also builds a house; the splits only fix which seeds the
benchmark reports on and which the training scripts may read.
"""

from __future__ import annotations

SPLITS: dict[str, range] = {
    "train": range(64),
    "val": range(64, 80),
    "test": range(80, 100),
}


def split_seeds(name: str) -> list[int]:
    """The scene seeds of split `name`."""
    try:
        return list(SPLITS[name])
    except KeyError:
        raise ValueError(f"unknown split {name!r}; known: {', '.join(SPLITS)}") from None
