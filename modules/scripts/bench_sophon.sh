#!/usr/bin/env bash
# SophonAK4 jets/s: our tagger (tract) vs onnxruntime on the same jets and thread counts, in
# one run. Usage: bash modules/scripts/bench_sophon.sh [N_JETS] [BATCH]
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
cd "$root"
n_jets="${1:-1000}"
batch="${2:-16}"
py="${PYTHON:-$root/.venv/bin/python}"
model="$root/../shared/models/sophonak4.onnx"
jets="$(mktemp -d)/jets.json"
"$py" modules/scripts/sophon_reference.py --jets-only --n-jets "$n_jets" --seed 7 --out "$jets"
cargo build --release -q -p hh4b-modules --example bench_sophon
bin="${CARGO_TARGET_DIR:-$root/target}/release/examples/bench_sophon"
grep -m1 "model name" /proc/cpuinfo
echo "load before: $(cut -d' ' -f1-3 /proc/loadavg)"
value() { awk -F' = ' '/^jets_per_s/ {print $2}'; }
printf "%-8s %-16s %-16s %s\n" threads "hh4b jets/s" "onnxruntime" ratio
for t in 1 2; do
  ours=$("$bin" --jets "$jets" --model "$model" --threads "$t" --batch "$batch" | value)
  theirs=$(PYTHONPATH=modules/scripts "$py" modules/scripts/bench_sophon.py --jets "$jets" \
    --model "$model" --threads "$t" --batch "$batch" | value)
  printf "%-8s %-16s %-16s %.2f\n" "$t" "$ours" "$theirs" "$(echo "$ours / $theirs" | bc -l)"
done
helper=$(PYTHONPATH=modules/scripts "$py" modules/scripts/bench_sophon.py --jets "$jets" \
  --model "$model" --threads 1 --helper --repeat 1 | value)
echo "onnxruntime as the published helper (1 jet per call, padded to 128, 1 thread): $helper jets/s"
echo "load after: $(cut -d' ' -f1-3 /proc/loadavg)"
