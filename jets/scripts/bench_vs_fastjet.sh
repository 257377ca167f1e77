#!/usr/bin/env bash
# CPU time per event of hh4b-jets against FastJet (C++ via python fastjet) in the same run, on
# the same events, both on one core (pinned to CPU 0 when taskset exists).
#
#   jets/scripts/bench_vs_fastjet.sh [FILE] [ROUNDS] [REPEATS]
#
# FILE: a Parquet file made by `hh4b generate` (default: the fixture's 250 events).
# The two programs take turns REPEATS times (default 4), each keeping its best of ROUNDS passes;
# the best of all turns is reported, so that a busy machine's slow moments hit both alike.
# PYTHON overrides the interpreter (default: the workspace's .venv); BENCH_BIN names an already
# built cluster_bench instead of building it here.
set -euo pipefail
cd "$(dirname "$0")/../.."
file="${1:-jets/tests/fixtures/fastjet_particles.parquet}"
rounds="${2:-5}"
repeats="${3:-4}"
python="${PYTHON:-.venv/bin/python}"
pin=()
if command -v taskset >/dev/null; then pin=(taskset -c 0); fi

bin="${BENCH_BIN:-}"
if [[ -z "$bin" ]]; then
    cargo build --quiet --release -p hh4b-jets --example cluster_bench
    bin="${CARGO_TARGET_DIR:-target}/release/examples/cluster_bench"
fi
rust="" fastjet=""
for _ in $(seq "$repeats"); do
    rust+="$("${pin[@]}" "$bin" "$file" "$rounds")"$'\n'
    fastjet+="$("${pin[@]}" "$python" jets/scripts/bench_fastjet.py "$file" "$rounds" 2>/dev/null | grep '^fastjet')"$'\n'
done
# The best (smallest) time per event of program $1 for collection $2 among the turns in $3.
us() { grep "^$1 $2:" <<<"$3" | sed -E 's/.*: ([0-9.]+) us\/event.*/\1/' | sort -g | head -1; }
echo "best of $repeats turns x $rounds passes over $(grep -m1 -o '[0-9]* events' <<<"$rust"):"
for c in ak4 ak8 ak8+trim; do
    awk -v c="$c" -v r="$(us rust "$c" "$rust")" -v f="$(us fastjet "$c" "$fastjet")" \
        'BEGIN { printf "%-9s rust %7.1f us/event, fastjet %7.1f us/event, rust/fastjet %.2f\n", c, r, f, r / f }'
done
echo "cpu: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'), load: $(cut -d' ' -f1-3 /proc/loadavg)"
