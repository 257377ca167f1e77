#!/usr/bin/env bash
# The two-stage fit on the main job's real classifier scores, one thread: pass 1 of
# configs/jetfree.toml (configs/jetfree/infer.toml) writes the ParT ensemble's scores of its
# 5 818 selected events, then `hh4b fit-masses` fits each model's scores and is timed.
#
#   massfit/scripts/bench_main_job_scores.sh [OUTDIR]     (default /tmp/hh4b-fit-scores;
#                                                        about 3 minutes on 2 cores)
#
# HH4B names the binary (default target/release/hh4b, built first).
set -euo pipefail
cd "$(dirname "$0")/../.."
out="${1:-/tmp/hh4b-fit-scores}"
hh4b="${HH4B:-target/release/hh4b}"
[ -n "${HH4B:-}" ] || cargo build --quiet --release
if [ ! -f "$out/ntuple.parquet" ]; then
  "$hh4b" run configs/jetfree/infer.toml --out "$out" --quiet \
    -s 'modules.ntuple.columns=["event", "process", "part.scores_0", "part.scores_1"]'
fi
for column in part.scores_0 part.scores_1; do
  start=$(date +%s.%N)
  summary=$("$hh4b" fit-masses "$out/ntuple.parquet" -o "$out/fits_$column.parquet" \
    --column "$column" --threads 1)
  end=$(date +%s.%N)
  rows=$(sed -E 's/^fitted ([0-9]+) rows.*/\1/' <<<"$summary")
  awk -v s="$start" -v e="$end" -v n="$rows" -v c="$column" -v line="$summary" \
    'BEGIN { printf "%s: %s; %.2f ms per fit (wall, reading and writing included)\n", c, line, 1e3 * (e - s) / n }'
done
