#!/usr/bin/env python3
"""Writes `ntuple_paper.root`: the fixture's events with the paper ntupler's real types.

    cargo test --workspace --no-run        # builds the write_vector_fixture example
    .venv/bin/python rootio/scripts/make_paper_ntuple_fixture.py [--writer PATH]

Run from the repository root, after `make_fixtures.py`. From `tests/data/ntuple.parquet` it
keeps the ntupler's branches (`shared/reference/jetfree_ntuple_branches.txt`) with the types
its `EventData.h` gives them: the `pass_*` flags as `int`, `jet_nparticles` / `fj_nparticles` as
`std::vector<float>`, `process_index` as `int`, `gen_weight` as `std::vector<float>` (one weight
per event, 1), the other lists as `std::vector<float>` / `std::vector<int>`, and no `event`,
`process` or `weight` branch. The `write_vector_fixture` example then writes it as a ROOT tree
`tree` (scalars as plain branches, lists as `std::vector` branch elements, as ROOT's
`tree->Branch(name, &vector)` writes them).
"""

import argparse
import pathlib
import subprocess
import tempfile

import pyarrow as pa
import pyarrow.parquet as pq

DATA = pathlib.Path(__file__).resolve().parent.parent / "tests" / "data"
BRANCHES = pathlib.Path(__file__).resolve().parents[3] / "shared/reference/jetfree_ntuple_branches.txt"


def ntupler_types():
    """Branch name -> C++ type, from the ntupler's branch list."""
    out = {}
    for line in BRANCHES.read_text().splitlines():
        if line.startswith("#") or not line.strip():
            continue
        name, cpp = line.split()
        out[name] = cpp
    return out


def arrow_type(cpp):
    return {"int": pa.int32(), "float": pa.float32(), "vector<float>": pa.list_(pa.float32()),
            "vector<int>": pa.list_(pa.int32())}[cpp]


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--writer", default="target/debug/examples/write_vector_fixture",
                        help="the built write_vector_fixture example")
    args = parser.parse_args()
    types = ntupler_types()
    table = pq.read_table(DATA / "ntuple.parquet")
    n = table.num_rows
    columns, names = [], []
    for name in table.column_names:
        if name not in types:
            continue
        columns.append(table[name].cast(arrow_type(types[name])))
        names.append(name)
    columns.append(pa.array([[1.0]] * n, type=pa.list_(pa.float32())))
    names.append("gen_weight")
    paper = pa.table(columns, names=names)
    missing = sorted(set(types) - set(names))
    print(f"{len(names)} of the ntupler's {len(types)} branches; not in the toy: {missing}")
    with tempfile.TemporaryDirectory() as tmp:
        parquet = pathlib.Path(tmp) / "ntuple_paper.parquet"
        pq.write_table(paper, parquet)
        subprocess.run([args.writer, str(parquet), str(DATA / "ntuple_paper.root")], check=True)


if __name__ == "__main__":
    main()
