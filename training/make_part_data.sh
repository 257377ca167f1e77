#!/usr/bin/env bash
# Training and test data for the toy event-level ParT, made with hh4b itself: toy h1h2 (flat
# (m_h1, m_h2) prior in [40, 200] GeV), qcd and ttbar events through the "4j" trigger
# (training/part_data.toml), written to Parquet with the columns models/part_toy_data_config.yaml
# needs (process_index 0 = QCD -> class 136, 1 = ttbar -> class 137, h1h2 -> mass cells 0..135).
#
#   training/make_part_data.sh [OUTDIR]        (default /tmp/hh4b-train/part; about 3 minutes,
#                                               0.45 GB, one thread)
#
# HH4B (default: hh4b on PATH) names the binary. Generated event counts and seeds are fixed so
# that the files are reproducible: see models/README.md for the selected counts.
set -euo pipefail
HH4B=${HH4B:-hh4b}
OUT=${1:-/tmp/hh4b-train/part}
HERE=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$OUT"
# name process generated-events seed
while read -r name process events seed; do
    [ -f "$OUT/$name.parquet" ] && { echo "have $OUT/$name.parquet"; continue; }
    nice -n 19 "$HH4B" run "$HERE/part_data.toml" \
        -s "source.process=\"$process\"" -s "source.events=$events" -s "source.seed=$seed" \
        --out "$OUT/run_$name" > "$OUT/run_$name.log" 2>&1
    mv "$OUT/run_$name/events.parquet" "$OUT/$name.parquet"
    grep -E "^(four_jet|out) " "$OUT/run_$name.log" | head -2 || true
    echo "wrote $OUT/$name.parquet"
done <<'LIST'
train_h1h2  h1h2  130000 101
train_qcd   qcd   400000 102
train_ttbar ttbar 16000  103
train_h1h2_2  h1h2  260000 104
train_qcd_2   qcd   400000 105
train_ttbar_2 ttbar 16000  106
test_h1h2   h1h2  20000  201
test_qcd    qcd   80000  202
test_ttbar  ttbar 4000   203
test_hh4b   hh4b  20000  204
test_zz4b   zz4b  20000  205
LIST
