"""Val mask AP of exported segmenters as they run (per camera), objects and furniture, each backend.

Writes `shipped_variants.json` beside this file. Each `--export` is a folder written by `pcrgn seg
export` (weights, graphs, manifests); each is scored on every view of `--val` with each backend
named, the network alone (a verifier beside the weights is left out). Run from the repository
root, e.g. the fourth schedule's export against the fifth's:

    python benchmarks/studies/segmenter_val_full/shipped_variants.py --val data/seg_val_full \\
        --export fourth=runs/export_fourth --export fifth=pcrgn/perception/learned/shipped \\
        --backends onnxruntime,onnxruntime-int8
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import torch
from input_variants import score

from pcrgn.perception.learned.postprocess import AP_POSTPROCESS
from pcrgn.perception.learned.quantize import int8_path
from pcrgn.perception.learned.report import collected_views
from pcrgn.perception.learned.runtime import LearnedSegmenter


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--val", type=Path, required=True)
    parser.add_argument("--export", action="append", required=True, help="NAME=FOLDER of a `pcrgn seg export`")
    parser.add_argument("--backends", default="onnxruntime,onnxruntime-int8")
    args = parser.parse_args()
    torch.set_num_threads(1)
    images, entries, annotations = collected_views(args.val)
    results = {}
    for named in args.export:
        name, folder = named.split("=", 1)
        weights = Path(folder) / "segmenter.pt"
        for backend in args.backends.split(","):
            if backend == "onnxruntime-int8" and not int8_path(weights).is_file():
                continue
            segmenter = LearnedSegmenter(weights, backend=backend, postprocess=AP_POSTPROCESS, verifier=False)
            results[f"{name}, {backend}"] = score(segmenter, images, entries, annotations)
            print(f"{name}, {backend}: {results[f'{name}, {backend}']}", flush=True)
    out = Path(__file__).with_name("shipped_variants.json")
    out.write_text(json.dumps({"val": str(args.val), "views": len(images), "variants": results}, indent=2) + "\n")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
