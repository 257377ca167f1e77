#!/usr/bin/env bash
# Soak run (docs/RELIABILITY.md): tests/configs/soak.toml over 10^5 and 10^6 toy events, peak
# RSS of each from /usr/bin/time -v. Bounded memory means the two peaks are about equal.
#   HH4B=path/to/hh4b tests/scripts/soak.sh [OUT_DIR]
set -euo pipefail
cd "$(dirname "$0")/../.."
HH4B="${HH4B:-target/release/hh4b}"
OUT="${1:-/tmp/hh4b-soak}"
for scale in 0.1 1; do
  hh=$(python3 -c "print(int(100000 * $scale))")
  qcd=$(python3 -c "print(int(800000 * $scale))")
  tt=$(python3 -c "print(int(100000 * $scale))")
  samples="[{process='hh4b', events=$hh}, {process='qcd', events=$qcd}, {process='ttbar', events=$tt}]"
  /usr/bin/time -v "$HH4B" run tests/configs/soak.toml --quiet --out "$OUT/$scale" \
    -s "source.samples=$samples" 2> "$OUT.$scale.time" | tail -1
  echo "events $((hh + qcd + tt)): $(grep -E 'Maximum resident|Elapsed' "$OUT.$scale.time" | tr -s ' ' | tr '\n' ';')"
done
