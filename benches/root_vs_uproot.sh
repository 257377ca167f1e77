#!/usr/bin/env bash
# Reading the paper's particle branches from a ROOT file: RootSource (hh4b) vs uproot, same
# file, same branches, in one run. Needs a release build and the venv (uproot, awkward).
#
#   benches/root_vs_uproot.sh [EVENTS] [CODEC]      (defaults: 20000 events, zlib)
#
# The file: toy ttbar events (`hh4b generate`) written by uproot (benches/root_uproot.py) with
# one basket per 1000 events. hh4b-rootio's reader (what RootSource's workers call, batches of
# 1024) runs with 1 and 2 threads, and so does `hh4b run` when $HH4B has RootSource; uproot
# (uproot.iterate, steps of 1024, Awkward arrays) is one Python thread.
set -euo pipefail
cd "$(dirname "$0")/.."
events=${1:-20000}
codec=${2:-zlib}
hh4b=${HH4B:-target/release/hh4b}
python=${PYTHON:-.venv/bin/python}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

branches=(part_px part_py part_pz part_energy part_mass part_pt part_eta part_phi part_d0val
          part_d0err part_dzval part_dzerr part_deta part_dphi part_dr part_charge part_pid
          pfcand_sum_HT)
"$hh4b" generate --process ttbar -n "$events" --seed 3 -o "$work/toy.parquet" >/dev/null
"$python" benches/root_uproot.py write "$work/toy.parquet" "$work/bench.root" --codec "$codec"
echo "== $events ttbar toy events, $(du -m "$work/bench.root" | cut -f1) MB ROOT ($codec), ${#branches[@]} branches; load: $(cut -d' ' -f1-3 /proc/loadavg)"
bench=${CARGO_TARGET_DIR:-target}/release/examples/read_bench
[ -x "$bench" ] || cargo build -q --release -p hh4b-rootio --example read_bench
full=$("$hh4b" describe RootSource >/dev/null 2>&1 && echo yes || echo no)
for round in 1 2; do
  for threads in 1 2; do
    "$bench" "$work/bench.root" "$threads" 1024 "${branches[@]}"
    if [ "$full" = yes ]; then  # the whole job: RootSource in the executor, Multiplicity, ColumnSummary
      printf 'hh4b run (RootSource), %s thread(s): ' "$threads"
      "$hh4b" run benches/root_bench.toml --quiet --threads "$threads" \
          -s "source.files=[\"$work/bench.root\"]" --out "$work/hh4b" | grep 'events/s'
    fi
  done
  "$python" benches/root_uproot.py read "$work/bench.root" "${branches[@]}"
done
