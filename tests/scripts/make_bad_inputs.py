#!/usr/bin/env python3
"""Writes the small Parquet files of the bad-input tests (tests/bad_input.rs).

Each file holds 20 events of 30 massless particles (part_px, part_py, part_pz, part_energy as
List<Float32>, plus event Int64), all well-formed except one defect:
  nan.parquet          part_px of event 7, particle 3 is NaN
  inf.parquet          part_energy of event 9, particle 1 is +inf
  neg_energy.parquet   part_energy of event 4, particle 2 is -5
  zero_energy.parquet  event 11, particle 0 has a zero four-vector
  empty_event.parquet  event 0 has no particles (valid: it has no jets)
  wrong_type.parquet   part_px is List<Int32> (a schema mistake)

Run: .venv/bin/python tests/scripts/make_bad_inputs.py
"""
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

OUT = Path(__file__).resolve().parent.parent / "fixtures" / "bad_input"
N_EVENTS, N_PART = 20, 30


def events():
    rng = np.random.default_rng(12)
    pt = rng.exponential(20.0, (N_EVENTS, N_PART)).astype(np.float32) + 1.0
    eta = rng.uniform(-2.5, 2.5, (N_EVENTS, N_PART)).astype(np.float32)
    phi = rng.uniform(-np.pi, np.pi, (N_EVENTS, N_PART)).astype(np.float32)
    px, py, pz = pt * np.cos(phi), pt * np.sin(phi), pt * np.sinh(eta)
    e = np.sqrt(px * px + py * py + pz * pz)
    return {"part_px": px, "part_py": py, "part_pz": pz, "part_energy": e}


def write(name, cols, empty_first=False, types=None):
    lists = {}
    for k, v in cols.items():
        rows = [list(r) for r in v]
        if empty_first:
            rows[0] = []
        lists[k] = pa.array(rows, pa.list_((types or {}).get(k, pa.float32())))
    table = pa.table({"event": pa.array(range(N_EVENTS), pa.int64()), **lists})
    pq.write_table(table, OUT / name)
    print("wrote", OUT / name)


def main():
    OUT.mkdir(parents=True, exist_ok=True)
    c = events()
    c["part_px"][7, 3] = np.nan
    write("nan.parquet", c)
    c = events()
    c["part_energy"][9, 1] = np.inf
    write("inf.parquet", c)
    c = events()
    c["part_energy"][4, 2] = -5.0
    write("neg_energy.parquet", c)
    c = events()
    for k in c:
        c[k][11, 0] = 0.0
    write("zero_energy.parquet", c)
    write("empty_event.parquet", events(), empty_first=True)
    c = events()
    c["part_px"] = np.round(c["part_px"]).astype(np.int32)
    write("wrong_type.parquet", c, types={"part_px": pa.int32()})


if __name__ == "__main__":
    main()
