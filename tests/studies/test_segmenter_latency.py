"""The segmenter latency studies: the verifier's paired timing on one frame of scene 80."""

from __future__ import annotations

import json

import pytest

from studies.segmenter_latency import fine_window_pair, verifier_pair


@pytest.mark.study
def test_the_verifier_pair_times_one_frame(tmp_path) -> None:
    assert callable(fine_window_pair.main)  # the other paired timing resolves its helpers too
    out = tmp_path / "verifier_pair.json"
    verifier_pair.main(["--views", "1", "--rounds", "1", "--out", str(out)])
    result = json.loads(out.read_text())
    assert list(result) == ["with_verifier_ms", "alone_ms", "second_look_ms", "crops_per_frame"]
    assert result["with_verifier_ms"] > 0 and result["alone_ms"] > 0 and result["second_look_ms"] > 0
    assert result["crops_per_frame"] == int(result["crops_per_frame"])  # one frame: its own crop count
