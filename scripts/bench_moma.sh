#!/usr/bin/env bash
# MOMA's arm (the default robot) on the test split, sim clock: the reference agents and PCRGN on
# the easy and grasp tracks and under the physical rules. For the wall-time ratio, each MOMA run
# of PCRGN's easy track and the oracle's goes beside the same run with the floating hand, one
# worker each, so both share the machine alike. Then the free hand's committed files are checked
# unchanged (studies/moma_benchmark). Results land in benchmarks/results/*_moma.json.
set -euo pipefail
cd "$(dirname "$0")/.."
out=benchmarks/results
free=out/free_hand_rerun
mkdir -p "$out" "$free"
run() {  # AGENT TRACK RULES ROBOT FILE
  pcrgn eval --agent "$1" --track "$2" --rules "$3" --robot "$4" --split test --clock sim --workers 1 --fresh --out "$5"
}
for agent in pcrgn oracle; do
  run "$agent" easy mrgnc moma "$out/${agent}_easy_moma.json" &
  run "$agent" easy mrgnc free-hand "$free/${agent}_easy.json" &
  wait
done
run pcrgn grasp mrgnc moma "$out/pcrgn_grasp_moma.json" &
run oracle grasp mrgnc moma "$out/oracle_grasp_moma.json" &
wait
run baseline easy mrgnc moma "$out/baseline_easy_moma.json" &
run pcrgn grasp mrgnc free-hand "$free/pcrgn_grasp.json" &
wait
run pcrgn easy physical moma "$out/pcrgn_easy_physical_moma.json" &
run oracle easy physical moma "$out/oracle_easy_physical_moma.json" &
wait
run pcrgn easy physical free-hand "$free/pcrgn_easy_physical.json" &
run baseline easy mrgnc free-hand "$free/baseline_easy.json" &
wait
python -m studies.moma_benchmark.summary --committed "$out" --rerun "$free" --moma "$out" \
  --out studies/moma_benchmark/moma_benchmark.json
