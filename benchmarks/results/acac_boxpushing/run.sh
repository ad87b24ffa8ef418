#!/usr/bin/env bash
# Item 9: ACAC on bp6, bp8, bp10, 5 seeds each, at the paper's budget (500K counted steps),
# reference (faithful) collection protocol, one core. Run from anywhere:
#   bash benchmarks/results/acac_boxpushing/run.sh          (ENVS, SEEDS, CORE override)
# Each run writes runs/<env>/acac/seed<k>/ (metrics.csv, status.json, checkpoints); a run that
# fails (e.g. a transient import error while colleagues edit the tree) is retried with
# resume=true. Curves are copied to curves/ and summarised by summarize.py.
set -uo pipefail
cd "$(dirname "$0")/../../.."
OUT=benchmarks/results/acac_boxpushing
mkdir -p "$OUT/curves"
for env in ${ENVS:-bp6 bp10 bp8}; do
  for seed in ${SEEDS:-0 1 2 3 4}; do
    dir=runs/$env/acac/seed$seed
    for attempt in 1 2 3 4 5 6 7 8 9 10; do
      if [ -f "$dir/status.json" ] && grep -q '"finished"' "$dir/status.json"; then break; fi
      resume=false; [ -f "$dir/checkpoints/last.pt" ] && resume=true
      [ -f "$dir/status.json" ] && [ "$resume" = false ] && overwrite=true || overwrite=false
      start=$(date +%s)
      if PYTHONPATH=src taskset -c "${CORE:-1}" python -m macmarl.train env="$env" seed="$seed" logger=disabled \
          logger.progress=lines resume=$resume overwrite=$overwrite >> "$OUT/logs_${env}_seed${seed}.txt" 2>&1; then
        echo "$env seed$seed $(( $(date +%s) - start )) s (attempt $attempt, resume=$resume)" >> "$OUT/wall_times.txt"
      else
        echo "$env seed$seed failed after $(( $(date +%s) - start )) s (attempt $attempt); retrying" >> "$OUT/wall_times.txt"
        sleep 30
      fi
    done
    [ -f "$dir/metrics.csv" ] && cp "$dir/metrics.csv" "$OUT/curves/${env}_seed${seed}.csv"
  done
done
