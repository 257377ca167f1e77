#!/usr/bin/env bash
# Training and test data for the toy event-level ParT, made with hh4b itself: toy h1h2 (flat
# (m_h1, m_h2) prior in [40, 200] GeV), qcd and ttbar events through the paper's training
# selection 4j3b OR 4j2b (training/part_data.toml), written to Parquet with the columns
# models/part_toy_data_config.yaml needs (process_index 0 = QCD -> class 136, 1 = ttbar ->
# class 137, h1h2 -> mass cells 0..135); test files of toy hh4b and zz4b beside them.
#
#   training/make_part_data.sh [OUTDIR]        (default /tmp/hh4b-train/part3; about 25 minutes
#                                               of one core, 0.5 GB)
#
# HH4B (default: hh4b on PATH) names the binary; JOBS (default 1) files are made at once, one
# thread each. Event counts and seeds are fixed so that the files are reproducible: SEED_OFFSET
# (default 0) is added to every seed for fresh events, SCALE (default 1) multiplies every
# count (a quick check); models/README.md has the selected counts.
# QCD is generated with the main job's generator-level filter (parton-level HT > 300 GeV), in
# files of 1.75 M generated events so that JOBS can share it out.
set -euo pipefail
HH4B=${HH4B:-hh4b}
OUT=${1:-/tmp/hh4b-train/part3}
JOBS=${JOBS:-1}
SEED_OFFSET=${SEED_OFFSET:-0}
SCALE=${SCALE:-1}
HERE=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$OUT"

# One file: name process generated-events seed [min_parton_ht]
make_one() {
    local name=$1 process=$2 seed=$(($4 + SEED_OFFSET)) ht=${5:-}
    local events
    events=$(awk -v n="$3" -v f="$SCALE" 'BEGIN { printf "%d", n * f }')
    [ -f "$OUT/$name.parquet" ] && { echo "have $OUT/$name.parquet"; return; }
    local filter=""
    [ -n "$ht" ] && filter=", min_parton_ht = $ht"
    nice -n 19 "$HH4B" run "$HERE/part_data.toml" \
        -s "source.samples=[{ process = \"$process\", events = $events$filter }]" \
        -s "source.seed=$seed" --out "$OUT/run_$name" > "$OUT/run_$name.log" 2>&1 ||
        { echo "$name failed: see $OUT/run_$name.log" >&2; return 1; }
    mv "$OUT/run_$name/events.parquet" "$OUT/$name.parquet"
    echo "wrote $OUT/$name.parquet ($(grep -E '^out ' "$OUT/run_$name.log" | head -1 | awk '{print $NF}') events)"
}
export -f make_one
export HH4B OUT SEED_OFFSET SCALE HERE

xargs -P "$JOBS" -L 1 bash -c 'make_one "$@"' _ <<'LIST'
train_qcd     qcd   1750000 102 300
train_qcd_2   qcd   1750000 105 300
train_qcd_3   qcd   1750000 111 300
train_qcd_4   qcd   1750000 112 300
train_qcd_5   qcd   1750000 113 300
train_qcd_6   qcd   1750000 114 300
train_qcd_7   qcd   1750000 115 300
train_qcd_8   qcd   1750000 116 300
train_h1h2    h1h2  130000  101
train_h1h2_2  h1h2  260000  104
train_ttbar   ttbar 30000   103
train_ttbar_2 ttbar 30000   106
test_qcd      qcd   700000  202 300
test_qcd_2    qcd   700000  207 300
test_h1h2     h1h2  20000   201
test_ttbar    ttbar 7000    203
test_hh4b     hh4b  20000   204
test_zz4b     zz4b  20000   205
LIST
