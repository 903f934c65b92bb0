"""A tiny run of pcrgn.perception.edge_study: its keys, and zero error for the exact mask."""

from __future__ import annotations

import numpy as np

from pcrgn.perception.edge_study import centroid_error_study, markdown
from pcrgn.sim.world import World


def test_tiny_study(world: World) -> None:
    result = centroid_error_study([0], dilations=(0, 2), views_per_scene=1, world=world)
    assert set(result) == {"config", "count", "errors"} and result["count"]["all"] > 0
    for ref in ("vs_exact", "vs_true"):
        for k in ("0", "2"):
            for method in ("raw", "clustered"):
                stats = result["errors"][ref]["all"][k][method]
                assert set(stats) == {"mean", "median", "p90"}
                assert all(np.isfinite(v) and v >= 0 for v in stats.values())
    assert result["errors"]["vs_exact"]["all"]["0"]["raw"]["p90"] < 1e-9
    assert "| vs_exact | 2 |" in markdown(result)
