"""The label fidelity study's script on the tiny grasp dataset's labels (house 0's mug)."""

from __future__ import annotations

import json

import pytest

from pcrgn.grasp.dataset.collect import labels_dir
from studies.grasp_label_fidelity.fidelity import main


@pytest.mark.study
def test_the_labels_score_as_the_benchmark_scores_them(tiny_grasp_data, tmp_path) -> None:
    out = tmp_path / "fidelity.json"
    folder, *_ = tiny_grasp_data
    main(
        ["--labels", str(labels_dir(folder)), "--instances", "2", "--scenes", "0", "--oracle-seeds", "2"]
        + ["--out", str(out)]
    )
    result = json.loads(out.read_text())
    (prototype,) = result["prototypes"]
    assert prototype["category"] == "mug" and prototype["best_label"] > 0
    assert result["summary"]["posed_best_agrees"] == 1  # the same function scores the posed grasp
    (shared,) = result["shared"]  # house 0 holds one labelled instance: the prototype itself
    assert shared["max_scale_error"] == 0.0 and shared["benchmark_on_instance"] == shared["best_label"]
    assert all(0.0 <= r["oracle_percentile"] <= 1.0 for r in result["prototypes"] + result["shared"])
