#!/usr/bin/env bash
# Issue 20's benchmark at its size, one process at a time (the machine is shared): every
# bench-study seed as its own process, then the baselines (cmaes, Optuna TPE) one process per
# bench, Structure 1 then Structure 3; each process appends its provenance header and lines to
# bench/results/bench_study.txt, the benches' optima kept in bench/results/bench_study_optima.json,
# and bench/bench_study_table.py merges them into bench/results/bench_study_table.txt.
#
#     bench/bench_study_all.sh [SEEDS] [STRUCTURES]      # default: 12 seeds (0-11), "1 3"
set -euo pipefail
cd "$(dirname "$0")/.."
seeds=${1:-12}
structures=${2:-1 3}
out=bench/results/bench_study.txt
optima=bench/results/bench_study_optima.json
run() { .venv/bin/python bench/bench_study.py --optima "$optima" "$@" >>"$out"; }
for structure in $structures; do
  for bench in A B C; do
    for seed in $(seq 0 $((seeds - 1))); do
      run --structure "$structure" --benches "$bench" --seeds "$seed" --methods "bench study"
    done
  done
  for bench in A B C; do
    run --structure "$structure" --benches "$bench" --seeds $(seq 0 $((seeds - 1))) \
      --methods cmaes tpe
  done
done
.venv/bin/python bench/bench_study_table.py >bench/results/bench_study_table.txt
