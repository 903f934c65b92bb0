"""How often does the point-model S_fc agree with an exact one? Force-closure yes/no on a box.

The grasp metric finds the jaw contacts on dense model points (`pcrgn.geometry.grasp_quality`).
For a box the exact answer is analytic, so this study measures that approximation alone:
- the reference: the closing line meets the box where it enters and leaves it (slab test), each
  crossing with its face's exact normal; jaw 1 takes the largest crossing in [0, w/2], jaw 2
  the smallest in [-w/2, 0] (each jaw from its own end to the centre, as dexnet's close_fingers);
  both present and apart -> the antipodal test, angle(normal line, line between the contacts)
  <= arctan(mu) at each contact; otherwise 2.
- the model: the project's own surface sampler on the same box (`sample_union_surface`, about one
  point per mm^2 with exact face normals), scored by `force_closure_coefficient`.
- the grasps: closing lines through random points of the box grown by `margin` on every side,
  in uniformly random directions, widths uniform in [0.02, 0.10] m, depths in GSNet's four.
  Randomised by `seed`; success = the same yes/no (S_fc < 2) as the reference.
`python -m studies.fc_agreement.fc_agreement --out out/fc_agreement.json`
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from pcrgn.geometry.grasp_quality import (
    FRICTION_COEFFICIENTS,
    LINE_RADIUS,
    ObjectModelPoints,
    force_closure_coefficient,
)
from pcrgn.geometry.grasps import GraspSet
from pcrgn.sim.assets.shapes import box, sample_union_surface

SETTINGS = {
    "box 5x3x2 cm, centres within 1 cm": ((0.05, 0.03, 0.02), 0.01),
    "box 5x3x2 cm, centres inside": ((0.05, 0.03, 0.02), 0.0),
    "box 3x2x1.5 cm, centres within 5 mm": ((0.03, 0.02, 0.015), 0.005),
}
"""name -> (box size (m), margin (m) around the box for the lines' centre points)."""
PRIMARY = "box 5x3x2 cm, centres within 1 cm"


def box_reference(grasps: GraspSet, half: np.ndarray) -> np.ndarray:
    """(N,) exact S_fc of each grasp on the origin-centred, axis-aligned box of half sizes `half`."""
    half = np.asarray(half, dtype=float)
    centre = grasps.translations + grasps.depths[:, None] * grasps.rotations[:, :, 0]
    b, w = grasps.rotations[:, :, 1], grasps.widths
    rows = np.arange(len(w))
    parallel = np.abs(b) < 1e-12
    inside = np.abs(centre) <= half
    with np.errstate(divide="ignore", invalid="ignore"):
        t1, t2 = (-half - centre) / b, (half - centre) / b
    enter = np.where(parallel, np.where(inside, -np.inf, np.inf), np.minimum(t1, t2))
    leave = np.where(parallel, np.where(inside, np.inf, -np.inf), np.maximum(t1, t2))
    k_in, k_out = np.argmax(enter, axis=1), np.argmin(leave, axis=1)
    s_in, s_out = enter[rows, k_in], leave[rows, k_out]
    # a face normal is +-e_k, so its angle with the line is arccos(|b_k|)
    cos_in, cos_out = np.abs(b[rows, k_in]), np.abs(b[rows, k_out])
    mus = np.array(FRICTION_COEFFICIENTS)
    out = np.full(len(w), 2.0)
    for i in np.flatnonzero(s_in < s_out):
        crossings = ((s_in[i], cos_in[i]), (s_out[i], cos_out[i]))
        jaw1 = [c for c in crossings if 0.0 <= c[0] <= w[i] / 2]
        jaw2 = [c for c in crossings if -w[i] / 2 <= c[0] <= 0.0]
        if not jaw1 or not jaw2:
            continue
        (s1, cos1), (s2, cos2) = max(jaw1), min(jaw2)
        if s1 <= s2:
            continue
        alpha = np.arccos(min(cos1, cos2, 1.0))
        passes = alpha <= np.arctan(mus) + 1e-9
        out[i] = mus[np.argmax(passes)] if passes.any() else 2.0
    return out


def random_box_grasps(half: np.ndarray, n: int, rng: np.random.Generator, margin: float) -> GraspSet:
    """`n` grasps whose closing lines pass through random points of the box grown by `margin`."""
    half = np.asarray(half, dtype=float)
    centre = rng.uniform(-half - margin, half + margin, size=(n, 3))
    closing = rng.normal(size=(n, 3))
    closing /= np.linalg.norm(closing, axis=1, keepdims=True)
    approach = np.cross(closing, rng.normal(size=(n, 3)))
    approach /= np.linalg.norm(approach, axis=1, keepdims=True)
    rotations = np.stack([approach, closing, np.cross(approach, closing)], axis=2)
    depths = rng.choice([0.01, 0.02, 0.03, 0.04], n)
    widths = rng.uniform(0.02, 0.10, n)
    return GraspSet.from_poses(rotations, centre - depths[:, None] * approach, widths, depths, heights=0.02)


def agreement(
    size: tuple[float, float, float],
    margin: float,
    n: int = 2000,
    seed: int = 0,
    line_radius: float = LINE_RADIUS,
) -> dict:
    """Force-closure yes/no agreement of the metric with the exact reference on one box."""
    size = np.asarray(size, dtype=float)
    points, normals = sample_union_surface([box(size, (1.0, 1.0, 1.0, 1.0))], 0.001, np.random.default_rng(seed))
    grasps = random_box_grasps(size / 2, n, np.random.default_rng(seed), margin)
    exact = box_reference(grasps, size / 2)
    model = force_closure_coefficient(grasps, ObjectModelPoints(points, normals), line_radius=line_radius)
    yes, truth = model < 2, exact < 2
    either = yes | truth
    return {
        "size": size.tolist(),
        "margin": margin,
        "grasps": n,
        "seed": seed,
        "line_radius": line_radius,
        "model_points": len(points),
        "reference_force_closure": float(truth.mean()),
        "model_force_closure": float(yes.mean()),
        "agreement": float(np.mean(yes == truth)),
        "agreement_where_either_force_closure": float(np.mean(yes[either] == truth[either])),
        "model_only": int(np.sum(yes & ~truth)),
        "reference_only": int(np.sum(~yes & truth)),
        "same_s_fc": float(np.mean(model == exact)),
    }


def study(n: int = 2000, seed: int = 0, line_radius: float = LINE_RADIUS) -> dict:
    return {name: agreement(size, margin, n, seed, line_radius) for name, (size, margin) in SETTINGS.items()}


def markdown(result: dict) -> str:
    lines = [
        "| setting | reference FC | model FC | agreement | where either FC | model only | reference only |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, r in result.items():
        lines.append(
            f"| {name} | {r['reference_force_closure']:.1%} | {r['model_force_closure']:.1%} | {r['agreement']:.1%} "
            f"| {r['agreement_where_either_force_closure']:.1%} | {r['model_only']} | {r['reference_only']} |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--grasps", type=int, default=2000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--line-radius", type=float, default=LINE_RADIUS)
    parser.add_argument("--out", type=Path, default=Path("out/fc_agreement.json"))
    args = parser.parse_args(argv)
    result = study(args.grasps, args.seed, args.line_radius)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=1))
    print(markdown(result))


if __name__ == "__main__":
    main()
