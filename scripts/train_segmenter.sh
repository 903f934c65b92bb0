#!/usr/bin/env bash
# Rebuild the shipped segmenter from nothing: collect its data sets, train it, export it into the
# package (weights, ONNX graph, manifests). Resumable at every step: rerun after an interruption.
# Each command runs on one core (--workers 1, --threads 1) except the last schedule, which ran with
# --threads 2 on an idle machine (the thread count can change a run's floating-point sums).
set -euo pipefail
cd "$(dirname "$0")/.."
data="${DATA:-data}"
run="${RUN:-runs/seg_main}"
pcrgn seg collect --split train --out "$data/seg_train" --workers "${WORKERS:-1}"
pcrgn seg collect --split val --out "$data/seg_val" --workers "${WORKERS:-1}"
pcrgn seg train --data "$data/seg_train" --val "$data/seg_val" --out "$run" --steps 5000 --batch-size 8 \
  --threads "${THREADS:-1}"
# A second cosine schedule from the first run's best weights, then a third from the second's
# (the shipped weights are the third's best).
pcrgn seg train --data "$data/seg_train" --val "$data/seg_val" --out "${run}_cont" --steps 4000 --batch-size 8 \
  --lr 1e-3 --seed 1 --init "$run/best.pt" --threads "${THREADS:-1}"
pcrgn seg train --data "$data/seg_train" --val "$data/seg_val" --out "${run}_cont2" --steps 7000 --batch-size 8 \
  --lr 1e-3 --seed 2 --init "${run}_cont/best.pt" --threads "${THREADS:-1}"
# A fourth schedule from the third's best on 640x480 frames (320x240 windows at full resolution
# and whole frames downsampled), shipped at 640x480: head frames in two passes (640x480 for
# small objects, 320x240 for furniture and large objects), hand frames at 320x240.
pcrgn seg collect --split train --scale 1 --out "$data/seg_train_full" --workers "${WORKERS:-1}"
pcrgn seg collect --split val --scale 1 --out "$data/seg_val_full" --workers "${WORKERS:-1}"
pcrgn seg train --data "$data/seg_train_full" --val "$data/seg_val_full" --out "${run}_full" --steps 4000 \
  --batch-size 8 --lr 1e-3 --seed 4 --eval-every 1000 --init "${run}_cont2/best.pt" --threads "${THREADS:-1}"
# A fifth schedule of the same recipe from the fourth's best.
pcrgn seg train --data "$data/seg_train_full" --val "$data/seg_val_full" --out "${run}_full2" --steps 6000 \
  --batch-size 8 --lr 1e-3 --seed 5 --eval-every 1000 --init "${run}_full/best.pt" --threads "${THREADS:-1}"
# A schedule from the fifth's best on the same views re-rendered with the objects' colours
# randomised less (--appearance mild).
pcrgn seg collect --split train --scale 1 --appearance mild --out "$data/seg_train_mild" --workers "${WORKERS:-1}"
pcrgn seg train --data "$data/seg_train_mild" --val "$data/seg_val_full" --out "${run}_mild" --steps 4000 \
  --batch-size 8 --lr 1e-3 --seed 7 --eval-every 1000 --init "${run}_full2/best.pt" --threads "${THREADS:-2}"
# The shipped weights: a schedule from that one's best on the same set, each box claiming up to 4
# anchors (thin boxes match few by IoU 0.5), exported with an 8-bit graph (the default backend where
# its val mask AP is within 0.01 of the float graph's and it is the fastest) and the runtime bar 0.4
# chosen on val (its detections score higher than the weights' before).
pcrgn seg train --data "$data/seg_train_mild" --val "$data/seg_val_full" --out "${run}_claimed4" --steps 4000 \
  --batch-size 8 --lr 1e-3 --seed 9 --eval-every 1000 --init "${run}_mild/best.pt" --claimed-anchors 4 \
  --threads "${THREADS:-2}"
pcrgn seg export --weights "${run}_claimed4/best.pt" --val "$data/seg_val_full" --input-size 640x480 \
  --camera-inputs head=640x480+320x240,hand=320x240 --int8 --score-threshold 0.4
# The second look: a verifier trained on crops of the shipped segmenter's detections on the train
# and val sets (harvested into the run folder), shipped beside it with the fusion and runtime bar
# chosen on val (studies/segmenter_val/verifier_fusion.py).
pcrgn seg verifier --data "$data/seg_train_mild" --val "$data/seg_val_full" --out "${run}_verifier" \
  --steps 6000 --all-symmetries --threads "${THREADS:-2}"
pcrgn seg ship-verifier --weights "${run}_verifier/best.pt" --alpha 0.5 --no-relabel --prefilter 1.0 \
  --score-threshold 0.3
