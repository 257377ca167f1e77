#!/usr/bin/env python3
"""Benchmark helper for benches/yields_10m.sh.

`make DIR ROWS` writes an ntuple of ROWS events split over five samples (hh4b, zz4b, zh4b,
qcd, ttbar; Parquet, zstd) with m1, m2, d_ens, path_p4j3b and a samples file for it.
`peer DIR` runs the same grouped yield as the SQL query with pyarrow + numpy (the peer).
"""
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

SAMPLES = [("hh4b", 0.0103, "signal"), ("zz4b", 0.14, "background"),
           ("zh4b", 0.08, "background"), ("qcd", 1.0e5, "background"),
           ("ttbar", 250.0, "background")]
SHARE = [0.1, 0.1, 0.1, 0.5, 0.2]


def make(out: Path, rows: int):
    out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(7)
    lines = ["luminosity_fb = 450\n"]
    for (name, xsec, kind), share in zip(SAMPLES, SHARE):
        n = int(rows * share)
        table = pa.table({
            "event": pa.array(np.arange(n, dtype=np.int64)),
            "m1": pa.array(rng.uniform(40, 250, n).astype(np.float32)),
            "m2": pa.array(rng.uniform(40, 250, n).astype(np.float32)),
            "d_ens": pa.array(rng.beta(5, 1, n)),
            "path_p4j3b": pa.array(rng.uniform(0, 1, n) < 0.6),
        })
        pq.write_table(table, out / f"{name}.parquet", compression="zstd", row_group_size=1 << 20)
        lines.append(f'[[sample]]\nname = "{name}"\nfiles = ["{name}.parquet"]\n'
                     f'xsec_pb = {xsec}\nn_gen = {n}\nkind = "{kind}"\n')
    (out / "samples.toml").write_text("\n".join(lines))
    print(f"wrote {rows} rows to {out}")


def peer(out: Path):
    start = time.perf_counter()
    rows = 0
    result = {}
    for (name, xsec, _), _ in zip(SAMPLES, SHARE):
        t = pq.read_table(out / f"{name}.parquet", columns=["m1", "m2", "d_ens", "path_p4j3b"])
        rows += t.num_rows
        m1 = t["m1"].to_numpy().astype(np.float64) - 125.0
        m2 = t["m2"].to_numpy().astype(np.float64) - 125.0
        along = (m1 + m2) / np.sqrt(2.0)
        across = (m1 - m2) / np.sqrt(2.0)
        mask = ((along / 15.0) ** 2 + (across / 10.0) ** 2 < 1.0) & (t["d_ens"].to_numpy() > 0.99) \
            & t["path_p4j3b"].to_numpy(zero_copy_only=False)
        weight = xsec * 450e3 / t.num_rows
        result[name] = (int(mask.sum()), float(mask.sum()) * weight)
    elapsed = time.perf_counter() - start
    for name, (n, y) in result.items():
        print(f"{name},{n},{y:.6g}")
    print(f"peer_seconds = {elapsed:.3f} ({rows / elapsed / 1e6:.1f} M rows/s)")


if __name__ == "__main__":
    {"make": lambda: make(Path(sys.argv[2]), int(sys.argv[3])),
     "peer": lambda: peer(Path(sys.argv[2]))}[sys.argv[1]]()
