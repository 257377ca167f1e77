#!/usr/bin/env bash
# Packs what training/gpu_train.sh needs on a GPU machine that reaches no registry, into .gpu/
# (ignored by git; the device tool carries it): the release hh4b binary, stripped and
# xz-compressed (it makes the fresh training events there), and the Python wheels that the
# machine's PyTorch image lacks (weaver-core and the parts of its stack the tensoriser imports),
# for that image's Python 3.12. About 31 MB; run once per build, from the repository root:
#
#   cargo build --release && training/gpu_prepare.sh
#
# then, where a GPU is lent, one device call from the repository root (see training/README.md):
#   run  command: "bash training/gpu_train.sh 5"   carry: [".gpu"]
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
KIT=$ROOT/.gpu
BIN=${HH4B:-$ROOT/target/release/hh4b}
[ -x "$BIN" ] || { echo "no release binary at $BIN: cargo build --release first" >&2; exit 1; }
[ -d "$ROOT/.git" ] && { grep -qx "/.gpu/" "$ROOT/.git/info/exclude" 2>/dev/null || echo "/.gpu/" >> "$ROOT/.git/info/exclude"; }
rm -rf "$KIT" && mkdir -p "$KIT/whl"
strip -o "$KIT/hh4b" "$BIN"
xz -T0 -6 "$KIT/hh4b"
python3 -m pip download -q --no-deps --only-binary=:all: --python-version 3.12 --implementation cp \
    --platform manylinux_2_28_x86_64 --platform manylinux_2_27_x86_64 \
    --platform manylinux_2_17_x86_64 --platform manylinux2014_x86_64 -d "$KIT/whl" \
    weaver-core==0.5.3 awkward==2.15.1 awkward-cpp==59 vector==1.9.0
git -C "$ROOT" rev-parse --short HEAD > "$KIT/commit"
du -sh "$KIT"
