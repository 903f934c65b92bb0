"""A tiny run of the edge-bleed study's script: its keys, and zero error for the exact mask."""

from __future__ import annotations

import json

import numpy as np
import pytest

from studies.edge_study.edge_study import main


@pytest.mark.study
def test_tiny_study(tmp_path, capsys) -> None:
    out = tmp_path / "edge_study.json"
    main(["--scenes", "0", "--dilations", "0,2", "--views", "1", "--out", str(out)])
    result = json.loads(out.read_text())
    assert set(result) == {"config", "count", "errors"} and result["count"]["all"] > 0
    for ref in ("vs_exact", "vs_true"):
        for k in ("0", "2"):
            for method in ("raw", "clustered"):
                stats = result["errors"][ref]["all"][k][method]
                assert set(stats) == {"mean", "median", "p90"}
                assert all(np.isfinite(v) and v >= 0 for v in stats.values())
    assert result["errors"]["vs_exact"]["all"]["0"]["raw"]["p90"] < 1e-9
    assert "| vs_exact | 2 |" in capsys.readouterr().out
