#!/usr/bin/env bash
# The floating hand's figures (--robot free-hand); scripts/bench_moma.sh runs them with the arm.
# The Contact-GraspNet peer (needs `bash scripts/install_contact_graspnet.sh` first) beside the
# analytic and learned detectors: on the val pieces (with Figure 4 of the most cluttered ones),
# then once on the test split: PCRGN's grasp track and physical rules with it, and the baseline
# agent grasping with it (the organisers' combination) on the easy track.
# Resumable: finished episodes are kept.
set -euo pipefail
cd "$(dirname "$0")/.."
export OMP_NUM_THREADS=1  # its sampling thrashes with two threads on a loaded 2-core machine
data="${DATA:-data}/grasp"
out=studies/contact_graspnet
pcrgn grasp eval --data "$data" --split val --detectors learned,analytic,contact-graspnet,contact-graspnet+widths \
  --limit 121 --out "$out/pieces_val.json" --picture "$out/pieces_val.png"
pcrgn eval --robot free-hand --agent pcrgn --track grasp --split test --clock sim --workers 2 --detector contact-graspnet \
  --out "$out/test/pcrgn_grasp.json"
pcrgn eval --robot free-hand --agent pcrgn --track easy --rules physical --split test --clock sim --workers 2 \
  --detector contact-graspnet --out "$out/test/pcrgn_easy_physical.json"
pcrgn eval --robot free-hand --agent baseline --track easy --split test --clock sim --workers 2 --detector contact-graspnet \
  --out "$out/test/baseline_easy.json"
