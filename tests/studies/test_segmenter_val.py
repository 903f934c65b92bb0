"""The segmenter val studies: every script resolves its siblings by absolute name, and the second-class
study runs on one collected view."""

from __future__ import annotations

import importlib
import json
from dataclasses import asdict

import pytest

from pcrgn.perception.learned.verifier import SHIPPED_VERIFIER
from studies.segmenter_val import verifier_second_class
from studies.segmenter_val.thin_tools import BARS

SCRIPTS = ("fine_window", "fine_window_margin", "input_variants", "shipped_variants", "thin_tools", "verifier_fusion")


@pytest.mark.study
def test_the_second_class_study_on_one_view(two_views, tmp_path, capsys) -> None:
    for name in SCRIPTS:
        assert callable(importlib.import_module(f"studies.segmenter_val.{name}").main)
    out = tmp_path / "verifier_second_class.json"
    verifier_second_class.main(["--val", str(two_views), "--limit", "1", "--out", str(out)])
    result = json.loads(out.read_text())
    runs = [f"{name}, {reading}" for reading in ("crop", "crop and mirror") for name in ("shipped", "second class")]
    assert list(result) == ["val", "views", "verifier", *runs]
    assert result["views"] == 1 and result["verifier"] == str(SHIPPED_VERIFIER)
    for run in runs:
        assert result[run]["fusion"] == asdict(verifier_second_class.SHIPPED)
        assert 0.0 <= result[run]["ap"] <= result[run]["ap50"] <= 1.0
        assert list(result[run]["bars"]) == [str(bar) for bar in BARS]
    assert f"wrote {out}" in capsys.readouterr().out
