#!/usr/bin/env bash
# Run-time speed of two hh4b binaries side by side, in one run (a build-setting change must
# not cost speed): the main job, the model benchmarks and the 10 M-row yield query, each
# binary in turn, and whether the two main-job reports agree number for number.
#   benches/two_binaries.sh OLD_BINARY NEW_BINARY
# Run from anywhere; uses ../shared/models and the Python of .venv (for the query's input).
set -euo pipefail
OLD=$(realpath "${1:?usage: two_binaries.sh OLD_BINARY NEW_BINARY}")
NEW=$(realpath "${2:?usage: two_binaries.sh OLD_BINARY NEW_BINARY}")
cd "$(dirname "$0")/.."
PY=${PYTHON:-.venv/bin/python}
OUT=${BENCH_DIR:-/tmp/hh4b-two-binaries}
ROWS=10000000
mkdir -p "$OUT"
[ -f "$OUT/yields/samples.toml" ] || "$PY" benches/yields_ntuple.py make "$OUT/yields" "$ROWS"
SQL="SELECT process, COUNT(*) AS events, SUM(weight) AS yield FROM events
     WHERE in_ellipse(m1, m2, 125, 125, 15, 10) AND d_ens > 0.99 AND path_p4j3b
     GROUP BY process ORDER BY process"
for side in old new; do
  bin=$OLD; [ "$side" = new ] && bin=$NEW
  echo "== $side: $bin"
  /usr/bin/time -f "main job: %e s wall" "$bin" run configs/jetfree.toml --out "$OUT/$side" --quiet
  grep -E "events in [0-9.]+ s on" "$OUT/$side/report.md"
  for m in "sophonak4.onnx --n-pf 32 --batch 16" "part_paper_random.onnx --n-pf 256 --batch 1"; do
    # shellcheck disable=SC2086
    echo "model-bench $m: $("$bin" model-bench ../shared/models/$m --threads 1 --iters 20 | grep ms_per_item)"
  done
  for i in 1 2 3; do
    /usr/bin/time -f "yields query: %e s" "$bin" yields --samples "$OUT/yields/samples.toml" \
      --threads 2 --format csv --sql "$SQL" > "$OUT/$side.yields.csv"
  done
done
# The reports, without their timing lines, must be the same.
strip() { grep -v -E "events in [0-9.]+ s on" "$1"; }
if diff <(strip "$OUT/old/report.md") <(strip "$OUT/new/report.md") > "$OUT/report.diff"; then
  echo "reports: the same, number for number (timings aside)"
else
  echo "reports differ: $OUT/report.diff"; exit 1
fi
diff "$OUT/old.yields.csv" "$OUT/new.yields.csv" && echo "yield tables: the same"
