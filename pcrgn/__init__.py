"""PCRGN: point-cloud-centric robotic grasping and navigation, with its MuJoCo household benchmark."""

from __future__ import annotations

from typing import Any

__version__ = "0.1.0"


def __getattr__(name: str) -> Any:
    """`pcrgn.evaluate`, imported on first use so that `import pcrgn` stays light."""
    if name == "evaluate":
        from pcrgn.api import evaluate

        return evaluate
    raise AttributeError(f"module 'pcrgn' has no attribute {name!r}")
