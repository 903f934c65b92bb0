"""The segmenter sizing study's script on one tiny network."""

from __future__ import annotations

import json

import pytest

from pcrgn.perception.learned.model import Yolact, YolactConfig, parameter_count
from studies.segmenter_sizing.sizing import main


@pytest.mark.study
def test_a_tiny_network_is_timed_on_both_backends(tmp_path, capsys) -> None:
    out = tmp_path / "segmenter_sizing.json"
    main(["--shape", "8", "32", "64", "64", "--repeats", "1", "--out", str(out)])
    (row,) = json.loads(out.read_text())
    config = YolactConfig(width=8, fpn_channels=32, input_height=64, input_width=64)
    assert (row["width"], row["fpn_channels"], row["input"]) == (8, 32, "64x64")
    assert row["parameters"] == parameter_count(Yolact(config))
    assert row["torch_ms"] > 0 and row["onnxruntime_ms"] > 0
    assert f"| 8 | 32 | 64x64 | {row['parameters']:,} |" in capsys.readouterr().out
