"""The segmenter val studies' shared command line: the val views they read, and where they write."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import torch

from pcrgn.perception.learned.data import collected_views


def parser(description: str, out: Path) -> argparse.ArgumentParser:
    """`--val` (views collected with --scale 1), `--limit` (only the first views) and `--out`
    (the JSON written, `out` by default: beside the study's script)."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--val", type=Path, required=True, help="val views collected with --scale 1")
    parser.add_argument("--limit", type=int, default=None, help="only the first N views (a quick look)")
    parser.add_argument("--out", type=Path, default=out, help="the JSON written")
    return parser


def read(args: argparse.Namespace) -> tuple[list, list, list]:
    """The (images, entries, annotations) of `args.val`, only its first `args.limit` views if given;
    torch on one thread, as every figure of these studies was measured."""
    torch.set_num_threads(1)
    images, entries, annotations = collected_views(args.val)
    if args.limit is None:
        return images, entries, annotations
    kept = {e["id"] for e in entries[: args.limit]}
    return images[: args.limit], entries[: args.limit], [a for a in annotations if a["image_id"] in kept]


def write(args: argparse.Namespace, results: dict) -> None:
    """The study's JSON in `args.out`: the val set read, then `results`."""
    args.out.write_text(json.dumps({"val": str(args.val), **results}, indent=2) + "\n")
    print(f"wrote {args.out}")
