"""An 8-bit graph of the segmenter for ONNX Runtime: static quantization calibrated on val views.

Weights per output channel and activations per tensor in 8-bit integers (QDQ format, min-max
ranges). The activation ranges are read off a fixed, seeded sample of val frames run at each
camera's own network inputs, so the graph is calibrated at the sizes and on the kind of images it
will see. `pcrgn seg export --int8` writes it beside the float graph as `segmenter.int8.onnx` and
makes it the default backend only where its val mask AP is within `AP_TOLERANCE` of the float
graph's and it is faster.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

INT8_SUFFIX = ".int8.onnx"
CALIBRATION_FRAMES = 48
"""Val frames whose activations set the ranges (each at every input of its camera)."""
AP_TOLERANCE = 0.01
"""The largest fall in val mask AP (COCO's 0-1 scale) for which the 8-bit graph may be the default."""


def int8_path(weights: Path) -> Path:
    """Where the 8-bit graph of a weights file lives: beside it, `<name>.int8.onnx`."""
    return Path(weights).with_suffix(INT8_SUFFIX)


def calibration_picks(views: int, count: int = CALIBRATION_FRAMES, seed: int = 0) -> list[int]:
    """The (sorted) positions of the `count` views, of `views`, whose activations calibrate the graph."""
    return sorted(np.random.default_rng(seed).choice(views, min(count, views), replace=False).tolist())


class _Calibration:
    """ONNX Runtime's calibration reader over a list of network inputs."""

    def __init__(self, inputs: list[np.ndarray]):
        self._inputs = iter(inputs)

    def get_next(self) -> dict[str, np.ndarray] | None:
        image = next(self._inputs, None)
        return None if image is None else {"images": image}


def quantize(float_graph: Path, out: Path, inputs: list[np.ndarray]) -> Path:
    """Write the 8-bit graph of `float_graph` to `out`, its activation ranges measured on `inputs`
    ((1, 3, h, w) float32 network inputs). Deterministic for the same graph and inputs."""
    from onnxruntime.quantization import CalibrationMethod, QuantFormat, QuantType, quantize_static
    from onnxruntime.quantization.shape_inference import quant_pre_process

    if not inputs:
        raise ValueError("quantization needs at least one calibration frame")
    with tempfile.TemporaryDirectory() as scratch:
        prepared = Path(scratch) / "prepared.onnx"  # shapes inferred and constants folded first, as advised
        quant_pre_process(str(float_graph), str(prepared))
        quantize_static(
            str(prepared),
            str(out),
            _Calibration(inputs),
            quant_format=QuantFormat.QDQ,
            per_channel=True,
            activation_type=QuantType.QUInt8,
            weight_type=QuantType.QInt8,
            calibrate_method=CalibrationMethod.MinMax,
        )
    return Path(out)
