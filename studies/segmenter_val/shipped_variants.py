"""Val mask AP of exported segmenters as they run (per camera), objects and furniture, each backend.

Writes `shipped_variants.json` beside this file (or `--out`). Each `--export` is a folder written by `pcrgn seg
export` (weights, graphs, manifests); each is scored on every view of `--val` with each backend
named, the network alone (a verifier beside the weights is left out). Run from the repository
root, e.g. the fourth schedule's export against the fifth's:

    python -m studies.segmenter_val.shipped_variants --val data/seg_val_full \\
        --export fourth=runs/export_fourth --export fifth=pcrgn/perception/learned/shipped \\
        --backends onnxruntime,onnxruntime-int8
"""

from __future__ import annotations

from pathlib import Path

from pcrgn.perception.learned.postprocess import AP_POSTPROCESS
from pcrgn.perception.learned.quantize import int8_path
from pcrgn.perception.learned.runtime import LearnedSegmenter
from studies.segmenter_val import val_views
from studies.segmenter_val.input_variants import score


def main(argv: list[str] | None = None) -> None:
    parser = val_views.parser(__doc__.splitlines()[0], Path(__file__).with_suffix(".json"))
    parser.add_argument("--export", action="append", required=True, help="NAME=FOLDER of a `pcrgn seg export`")
    parser.add_argument("--backends", default="onnxruntime,onnxruntime-int8")
    args = parser.parse_args(argv)
    images, entries, annotations = val_views.read(args)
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
    val_views.write(args, {"views": len(images), "variants": results})


if __name__ == "__main__":
    main()
