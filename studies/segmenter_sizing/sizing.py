"""Network latency by width and input size, for choosing the segmenter's shape (ONNX Runtime and
torch, one thread each, in one run, so the ratios hold on a noisy machine).

    python -m studies.segmenter_sizing.sizing --repeats 20 --out out/segmenter_sizing.json
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from pcrgn.perception.learned.model import Yolact, YolactConfig, parameter_count
from pcrgn.perception.learned.runtime import export_onnx

SHAPES = (
    (8, 32, 240, 320),
    (12, 48, 240, 320),
    (16, 64, 240, 320),
    (24, 96, 240, 320),
    (16, 64, 192, 256),
    (16, 64, 480, 640),
)
"""(width, FPN channels, input height, input width)."""


def _median_ms(run, repeats: int) -> float:
    run()
    times = []
    for _ in range(repeats):
        started = time.perf_counter()
        run()
        times.append(time.perf_counter() - started)
    return 1000 * statistics.median(times)


def network_latency(shapes=SHAPES, repeats: int = 20) -> list[dict]:
    """Per shape: parameters and the median forward time (ms) on torch and ONNX Runtime."""
    import onnxruntime

    torch.set_num_threads(1)
    rows = []
    for width, fpn, height, image_width in shapes:
        config = YolactConfig(width=width, fpn_channels=fpn, input_height=height, input_width=image_width)
        model = Yolact(config).eval()
        images = np.random.default_rng(0).random((1, 3, height, image_width), dtype=np.float32)
        with tempfile.TemporaryDirectory() as folder:
            path = export_onnx(model, Path(folder) / "model.onnx")
            options = onnxruntime.SessionOptions()
            options.intra_op_num_threads = 1
            session = onnxruntime.InferenceSession(str(path), options, providers=["CPUExecutionProvider"])
            onnx_ms = _median_ms(lambda s=session, x=images: s.run(None, {"images": x}), repeats)
        with torch.no_grad():
            torch_ms = _median_ms(lambda m=model, x=images: m(torch.from_numpy(x)), repeats)
        rows.append(
            {
                "width": width,
                "fpn_channels": fpn,
                "input": f"{image_width}x{height}",
                "parameters": parameter_count(model),
                "torch_ms": round(torch_ms, 1),
                "onnxruntime_ms": round(onnx_ms, 1),
            }
        )
    return rows


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=20)
    parser.add_argument(
        "--shape",
        type=int,
        nargs=4,
        action="append",
        metavar=("WIDTH", "FPN", "HEIGHT", "IMAGE_WIDTH"),
        help="a network shape to time instead of the study's (repeatable)",
    )
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args(argv)
    rows = network_latency(SHAPES if args.shape is None else tuple(map(tuple, args.shape)), args.repeats)
    print("| width | FPN | input | parameters | torch (ms) | ONNX Runtime (ms) |\n|---|---|---|---|---|---|")
    for r in rows:
        print(
            f"| {r['width']} | {r['fpn_channels']} | {r['input']} | {r['parameters']:,} | {r['torch_ms']} | "
            f"{r['onnxruntime_ms']} |"
        )
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(rows, indent=2))


if __name__ == "__main__":
    main()
