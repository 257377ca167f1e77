#!/usr/bin/env bash
# Skim throughput and peak memory: hh4b vs pyarrow on the same file, same columns, same cut,
# same thread count, in one run. Needs a release build and the venv (tools/requirements.txt).
#
#   benches/skim_vs_pyarrow.sh [EVENTS] [THREADS]     (defaults: 20000 events, 2 threads)
#
# Also runs both on a 10x larger file to compare peak memory (bounded streaming).
set -euo pipefail
cd "$(dirname "$0")/.."
events=${1:-20000}
threads=${2:-2}
hh4b=${HH4B:-target/release/hh4b}
python=${PYTHON:-.venv/bin/python}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

measure() { # label command... ; prints the tool's own rate, wall seconds and peak RSS
  local label=$1; shift
  /usr/bin/time -f "$label: wall %e s, peak RSS %M KB" "$@" 2>&1 | grep -v '^wrote'
}

for scale in 1 10; do
  n=$((events * scale))
  input="$work/ttbar-$n.parquet"
  "$hh4b" generate --process ttbar -n "$n" --seed 3 -o "$input" --threads "$threads" >/dev/null
  size=$(du -m "$input" | cut -f1)
  echo "== $n ttbar toy events ($size MB, $("$python" -c "import pyarrow.parquet as pq,sys; m=pq.ParquetFile(sys.argv[1]).metadata; print(m.num_row_groups)" "$input") row groups), $threads threads"
  measure "hh4b   " "$hh4b" run benches/skim_bench.toml --quiet --threads "$threads" \
      -s "source.files=[\"$input\"]" --out "$work/hh4b-$n"
  measure "pyarrow" "$python" benches/skim_pyarrow.py "$input" "$work/pyarrow-$n.parquet" "$threads" 1024
  "$python" - "$work/hh4b-$n/skim.parquet" "$work/pyarrow-$n.parquet" <<'PY'
import sys, pyarrow.parquet as pq
a, b = (pq.read_table(p) for p in sys.argv[1:3])
assert a.num_rows == b.num_rows, (a.num_rows, b.num_rows)
assert a.column("event").equals(b.column("event")), "different events kept"
assert a.column("part_px").combine_chunks().equals(b.column("part_px").combine_chunks()), "different particles"
print(f"same {a.num_rows} events kept by both")
PY
done
