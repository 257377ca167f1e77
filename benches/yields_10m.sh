#!/usr/bin/env bash
# A grouped yield query over a 10 M-row ntuple: `hh4b yields` (DataFusion) against the same
# selection and sums with pyarrow + numpy, on the same files, in one run.
#   benches/yields_10m.sh [ROWS] [THREADS]
set -euo pipefail
cd "$(dirname "$0")/.."
ROWS=${1:-10000000}
THREADS=${2:-2}
PY=${PYTHON:-.venv/bin/python}
DIR=${BENCH_DIR:-/tmp/hh4b-yields-bench}
cargo build --release --quiet --bin hh4b
HH4B=${CARGO_TARGET_DIR:-target}/release/hh4b
[ -f "$DIR/samples.toml" ] && [ "$(cat "$DIR/.rows" 2>/dev/null)" = "$ROWS" ] || {
  "$PY" benches/yields_ntuple.py make "$DIR" "$ROWS"; echo "$ROWS" > "$DIR/.rows"; }
SQL="SELECT process, COUNT(*) AS events, SUM(weight) AS yield FROM events
     WHERE in_ellipse(m1, m2, 125, 125, 15, 10) AND d_ens > 0.99 AND path_p4j3b
     GROUP BY process ORDER BY process"
echo "== hh4b yields ($THREADS threads, $ROWS rows)"
for i in 1 2 3; do
  /usr/bin/time -f "hh4b_seconds = %e (peak RSS %M kB)" \
    "$HH4B" yields --samples "$DIR/samples.toml" --threads "$THREADS" --format csv --sql "$SQL"
done
echo "== pyarrow + numpy"
for i in 1 2 3; do "$PY" benches/yields_ntuple.py peer "$DIR"; done
