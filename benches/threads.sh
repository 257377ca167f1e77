#!/usr/bin/env bash
# `threads` is the job's cores: the first pass of the main job (configs/jetfree/infer.toml) at
# --threads 1 and 2, timed by /usr/bin/time: wall, CPU (user + sys), CPU / wall, and the
# speed-up 1 -> 2. At --threads 1 the CPU / wall ratio must stay at or below 1.1 (issue 23).
#
#   benches/threads.sh [QCD_EVENTS]     (default 120000 generated QCD events, the rest scaled
#                                        to the main job's proportions; HH4B=path/to/hh4b)
set -euo pipefail
cd "$(dirname "$0")/.."
qcd=${1:-120000}
hh4b=${HH4B:-target/release/hh4b}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
# The main job's samples, a tenth of the QCD by default (infer.toml: 12k/8k/8k/1.2M/12k).
samples="source.samples=[{process='hh4b', events=$((qcd / 100))}, {process='zz4b', events=$((qcd / 150))}, \
{process='zh4b', events=$((qcd / 150))}, {process='qcd', events=$qcd, min_parton_ht=300.0}, \
{process='ttbar', events=$((qcd / 100))}]"
for threads in 1 2; do
  /usr/bin/time -f "%e %U %S" -o "$work/time.$threads" \
    "$hh4b" run configs/jetfree/infer.toml --quiet --threads "$threads" -s "$samples" \
    --out "$work/out.$threads" > "$work/log.$threads"
  read -r wall user sys < "$work/time.$threads"
  awk -v t="$threads" -v w="$wall" -v u="$user" -v s="$sys" -v line="$(grep "events/s" "$work/log.$threads")" \
    'BEGIN { printf "threads %d: wall %.1f s, CPU %.1f s, CPU/wall %.2f (%s)\n", t, w, u + s, (u + s) / w, line }'
done
awk -v a="$(cut -d' ' -f1 "$work/time.1")" -v b="$(cut -d' ' -f1 "$work/time.2")" \
  'BEGIN { printf "speed-up 1 -> 2 threads: %.2fx\n", a / b }'
cmp "$work/out.1/ntuple.parquet" "$work/out.2/ntuple.parquet" && echo "ntuples identical"
