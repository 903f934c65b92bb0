"""The run configs: one base's fields and checks for the segmenter's, the verifier's and the grasp
network's, and the `config.json` of a run saved before they shared it still resumes."""

from __future__ import annotations

import json

import pytest

from pcrgn.grasp.learned.train import GraspTrainConfig
from pcrgn.perception.learned.train import TrainConfig
from pcrgn.perception.learned.verifier import VerifierTrainConfig
from pcrgn.training import Run, TrainingConfig

SAVED_BEFORE_THE_BASE = {
    TrainConfig: {
        "steps": 6000,
        "batch_size": 8,
        "lr": 0.002,
        "weight_decay": 0.0005,
        "warmup": 200,
        "checkpoint_every": 100,
        "eval_every": 500,
        "val_limit": 300,
        "log_every": 20,
        "seed": 0,
        "threads": 2,
    },
    VerifierTrainConfig: {
        "steps": 3000,
        "batch_size": 128,
        "lr": 0.002,
        "weight_decay": 0.0001,
        "warmup": 100,
        "label_smoothing": 0.05,
        "checkpoint_every": 100,
        "eval_every": 250,
        "log_every": 50,
        "seed": 0,
        "threads": 2,
        "all_symmetries": False,
    },
    GraspTrainConfig: {
        "steps": 6000,
        "batch_size": 4,
        "lr": 0.001,
        "weight_decay": 0.0001,
        "warmup": 200,
        "checkpoint_every": 50,
        "eval_every": 500,
        "val_limit": 100,
        "log_every": 20,
        "seed": 0,
        "threads": 1,
        "head_share": 0.25,
        "label": "quality",
    },
}
"""The defaults' config.json entries, bar the nested network configs, as each config wrote them
when it declared all its fields itself."""

KINDS = list(SAVED_BEFORE_THE_BASE)


@pytest.mark.parametrize("kind", KINDS, ids=lambda k: k.__name__)
def test_a_run_saved_before_the_shared_base_resumes(kind: type[TrainingConfig], tmp_path) -> None:
    config = kind().to_dict()
    written = json.loads(json.dumps(config))
    nested = {k: v for k, v in written.items() if isinstance(v, dict)}  # the networks' configs, unchanged
    saved = {**SAVED_BEFORE_THE_BASE[kind], **nested}
    assert written == saved  # the same keys, the same defaults
    (tmp_path / "config.json").write_text(json.dumps(saved, indent=2))
    Run(tmp_path, config)  # a key added, lost or changed would be refused as another config
    with pytest.raises(ValueError, match=r"another config \(seed\)"):
        Run(tmp_path, kind(seed=1).to_dict())


@pytest.mark.parametrize("kind", KINDS, ids=lambda k: k.__name__)
def test_every_config_checks_the_shared_fields(kind: type[TrainingConfig]) -> None:
    with pytest.raises(ValueError, match=rf"{kind.__name__}\.log_every must be at least 1, got 0"):
        kind(log_every=0)
    with pytest.raises(ValueError, match="lr must be positive"):
        kind(lr=0.0)
    short = kind(steps=10, warmup=2)
    rates = [short.rate(0), short.rate(2), short.rate(10)]  # half-way up the warm-up, the peak, the end
    assert rates == pytest.approx([f * short.lr for f in (0.5, 1.0, 0.05)])


def test_the_configs_check_their_own_fields() -> None:
    for make, field in (
        (lambda: TrainConfig(val_limit=0), "val_limit"),
        (lambda: GraspTrainConfig(val_limit=0), "val_limit"),
        (lambda: GraspTrainConfig(head_share=1.5), "head_share"),
        (lambda: GraspTrainConfig(label="other"), "label"),
        (lambda: VerifierTrainConfig(label_smoothing=1.0), "label_smoothing"),
    ):
        with pytest.raises(ValueError, match=field):
            make()
