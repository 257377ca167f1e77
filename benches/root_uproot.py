#!/usr/bin/env python3
"""The uproot side of benches/root_vs_uproot.sh.

    root_uproot.py write IN.parquet OUT.root [--chunk 1000] [--codec zlib|lz4|zstd|lzma]
    root_uproot.py read FILE.root BRANCH... [--step 1024]

`write` turns toy events into a TTree `tree` with the paper's particle branches as counted
arrays (`part_px[npart]`, ...) and the event sums, one basket per `--chunk` events (as ROOT's
auto-flush would). `read` iterates the branches with `uproot.iterate` in steps of `--step`
entries into Awkward arrays (the jagged equivalent of Arrow lists) and prints its rate.
"""

import argparse
import time

import awkward as ak
import pyarrow.parquet as pq
import uproot

CODECS = {"zlib": uproot.ZLIB(1), "lz4": uproot.LZ4(1), "zstd": uproot.ZSTD(1), "lzma": uproot.LZMA(1)}


def write(args):
    table = pq.read_table(args.input)
    particles = [c for c in table.column_names if c.startswith("part_")]
    sums = [c for c in table.column_names if c.startswith("pfcand_sum_")]
    with uproot.recreate(args.output, compression=CODECS[args.codec]) as f:
        tree = None
        for batch in table.to_batches(max_chunksize=args.chunk):
            part = ak.zip({c[len("part_"):]: ak.from_arrow(batch.column(c)) for c in particles})
            branches = {"part": part}
            branches.update({c: batch.column(c).to_numpy() for c in sums})
            if tree is None:
                tree = f.mktree("tree", {k: v.type.content if isinstance(v, ak.Array) else v.dtype
                                         for k, v in branches.items()})
            tree.extend(branches)


def read(args):
    start = time.perf_counter()
    n = 0
    for chunk in uproot.iterate(f"{args.input}:tree", args.branches, step_size=args.step, library="ak"):
        n += len(chunk)
    dt = time.perf_counter() - start
    print(f"uproot {uproot.__version__}: {n} events, {n / dt:.0f} events/s ({dt:.2f} s)")


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = p.add_subparsers(required=True)
    w = sub.add_parser("write")
    w.add_argument("input")
    w.add_argument("output")
    w.add_argument("--chunk", type=int, default=1000)
    w.add_argument("--codec", choices=sorted(CODECS), default="zlib")
    w.set_defaults(run=write)
    r = sub.add_parser("read")
    r.add_argument("input")
    r.add_argument("branches", nargs="+")
    r.add_argument("--step", type=int, default=1024)
    r.set_defaults(run=read)
    args = p.parse_args()
    args.run(args)


if __name__ == "__main__":
    main()
