#!/usr/bin/env bash
# Issue 20's benchmark at its size, one process after another: every bench-study seed as its
# own process, then the baselines (cmaes, Optuna TPE) one process per bench. Each structure
# appends its provenance headers and lines to its own file, bench/results/bench_study_sN.txt, so
# two structures can run side by side (one per core); the benches' optima are kept in
# bench/results/bench_study_optima.json, and bench/bench_study_table.py merges every file into
# bench/results/bench_study_table.txt.
#
#     bench/bench_study_all.sh [SEEDS] [STRUCTURES] [BASELINE_SEEDS]
#         defaults: 12 bench-study seeds (0-11), structures "1 3", baselines on as many seeds
#     bench/bench_study_all.sh 12 1 3 & bench/bench_study_all.sh 12 3 3 & wait   # what ran
#     bench/bench_study_all.sh table                                             # the table only
set -euo pipefail
cd "$(dirname "$0")/.."
results=bench/results
table() {
  .venv/bin/python bench/bench_study_table.py "$results"/bench_study_s*.txt \
    >"$results/bench_study_table.txt"
}
if [ "${1:-}" = "table" ]; then table; exit 0; fi
seeds=${1:-12}
structures=${2:-1 3}
baseline_seeds=${3:-$seeds}
optima=$results/bench_study_optima.json
for structure in $structures; do
  out=$results/bench_study_s$structure.txt
  run() { .venv/bin/python bench/bench_study.py --optima "$optima" --structure "$structure" "$@" >>"$out"; }
  for bench in A B C; do
    for seed in $(seq 0 $((seeds - 1))); do
      run --benches "$bench" --seeds "$seed" --methods "bench study"
    done
  done
  for bench in A B C; do
    run --benches "$bench" --seeds $(seq 0 $((baseline_seeds - 1))) --methods cmaes tpe
  done
done
table
