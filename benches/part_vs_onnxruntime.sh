#!/usr/bin/env bash
# ParT events/s: `hh4b model-bench` (tract, our loader and runner) vs onnxruntime (Python) on
# the same model, shapes and thread counts, in one run.
#
#   benches/part_vs_onnxruntime.sh [MODEL] [ITERS]
#
# MODEL defaults to ../shared/models/part_paper_random.onnx (or rebuild it with
# training/export_part.py). Shapes: n_pf = 256 (the data config's length, every event padded)
# and the toy's mean multiplicity (events fed at their real count), batch 1 and 4, threads 1
# and 2. With 2 threads hh4b runs two batches at once, onnxruntime one batch on 2 intra-op
# threads: both figures are wall time per event. Needs `cargo build --release --bin hh4b` and
# the venv with onnxruntime. N_PF_LIST, BATCH_LIST and THREADS_LIST (space-separated) override the shapes.
# HH4B_BEFORE=<another hh4b binary> adds its column (e.g. a build before an optimisation).
# ROUNDS=N runs every side N times, alternating, and prints the medians (a shared VM's speed
# drifts by 20 % within minutes).
set -euo pipefail
cd "$(dirname "$0")/.."
model=${1:-../shared/models/part_paper_random.onnx}
iters=${2:-3}
hh4b=${HH4B:-${CARGO_TARGET_DIR:-target}/release/hh4b}
python=${PYTHON:-.venv/bin/python}
value() { awk -F' = ' '/^ms_per_item/ {print $2}'; }
grep -m1 "model name" /proc/cpuinfo
echo "cores: $(nproc); load before: $(cut -d' ' -f1-3 /proc/loadavg)"
before=${HH4B_BEFORE:-}
rounds=${ROUNDS:-1}
# The median of the values on stdin (one a line).
median() { sort -g | awk '{v[NR] = $1} END {print (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2}'; }
bench() { "$1" model-bench "$model" --n-pf "$n_pf" --batch "$batch" --threads "$t" --iters "$iters" | value; }
echo "median of $rounds round(s), the sides alternating within each"
printf "%-6s %-6s %-8s %-14s %-14s %-14s %s\n" n_pf batch threads "hh4b ms/ev" "ort ms/ev" "hh4b/ort speed" "${before:+before ms/ev}"
for n_pf in ${N_PF_LIST:-256 213}; do
  for batch in ${BATCH_LIST:-1 4}; do
    for t in ${THREADS_LIST:-1 2}; do
      ours="" theirs="" old=""
      for _ in $(seq "$rounds"); do
        ours+="$(bench "$hh4b")"$'\n'
        theirs+="$("$python" benches/model_bench_ort.py "$model" --n-pf "$n_pf" --batch "$batch" --threads "$t" --iters "$iters" | value)"$'\n'
        if [ -n "$before" ]; then
          old+="$(bench "$before")"$'\n'
        fi
      done
      ours=$(printf "%s" "$ours" | median)
      theirs=$(printf "%s" "$theirs" | median)
      [ -n "$old" ] && old=$(printf "%s" "$old" | median)
      printf "%-6s %-6s %-8s %-14s %-14s %-14.2f %s\n" "$n_pf" "$batch" "$t" "$ours" "$theirs" "$(echo "$theirs / $ours" | bc -l)" "$old"
    done
  done
done
echo "load after: $(cut -d' ' -f1-3 /proc/loadavg)"
