#!/usr/bin/env bash
# Fits per second of hh4b-massfit's two-stage fit against the scipy reference, on the same
# 200 fixture events, both on one core (BLAS threads off, pinned to CPU 0 when taskset exists).
#
#   massfit/scripts/bench_vs_scipy.sh [ROUNDS]      (Rust repeats the 200 events ROUNDS times)
#
# PYTHON overrides the interpreter (default: the workspace's .venv).
set -euo pipefail
cd "$(dirname "$0")/../.."
rounds="${1:-20}"
python="${PYTHON:-.venv/bin/python}"
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
pin=()
if command -v taskset >/dev/null; then pin=(taskset -c 0); fi

cargo build --quiet --release -p hh4b-massfit --example fit_bench
bin="${CARGO_TARGET_DIR:-target}/release/examples/fit_bench"
rust_line="$("${pin[@]}" "$bin" "$rounds")"
scipy_line="$("${pin[@]}" "$python" massfit/scripts/scipy_reference.py --bench)"
echo "$rust_line"
echo "$scipy_line"
rate() { sed -E 's/.*= ([0-9.]+) fits\/s.*/\1/' <<<"$1"; }
cpu="$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //')"
awk -v r="$(rate "$rust_line")" -v s="$(rate "$scipy_line")" -v cpu="$cpu" \
    'BEGIN { printf "ratio rust/scipy: %.0fx (one core of %s)\n", r / s, cpu }'
