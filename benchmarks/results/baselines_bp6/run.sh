#!/usr/bin/env bash
# Issue 5 measurement: every baseline on BoxPushing-6 at the paper budget (500K counted steps),
# one seed, reference (faithful) collection, one core. Run from the repository root:
#   bash benchmarks/results/baselines_bp6/run.sh
# Run directories go under $RUNS (default /tmp/macmarl_baselines); curves and logs are copied here.
# EXTRA adds overrides and TAG names them, e.g. TAG=_clr3e-3 EXTRA=algo.c_lr=3e-3 PAIRS=acac_vanilla:bp6.
set -euo pipefail
cd "$(dirname "$0")/../../.."
OUT=benchmarks/results/baselines_bp6
RUNS=${RUNS:-/tmp/macmarl_baselines}
for pair in ${PAIRS:-acac_vanilla:bp6 mac_niacc:bp6 mac_iaicc:bp6 mappo:bp6_micro}; do
  algo=${pair%%:*}; env=${pair##*:}; seed=${SEED:-0}
  name=$algo${TAG:-}
  dir=$RUNS/$env/$name/seed$seed
  start=$(date +%s)
  PYTHONPATH=src taskset -c ${CORE:-0} python -m macmarl.train algo=$algo env=$env seed=$seed logger=disabled \
    logger.progress=lines run_dir=$dir overwrite=true ${EXTRA:-} > "$OUT/logs_${name}_${env}_seed${seed}.txt" 2>&1
  echo "$name $env seed$seed $(( $(date +%s) - start )) s" >> "$OUT/wall_times.txt"
  mkdir -p "$OUT/curves"
  cp "$dir/metrics.csv" "$OUT/curves/${name}_${env}_seed${seed}.csv"
done
