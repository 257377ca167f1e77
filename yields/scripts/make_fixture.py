#!/usr/bin/env python3
"""Writes the small ntuple the SQL tests read (yields/tests/fixtures/*.parquet).

Every event is written out by hand so that the expected yields can be worked out on paper;
the comments give each event's place in the windows the tests use:
  E = ellipse (125, 125), a = 15 along the diagonal, b = 10 across (the jet-free region)
  C = circle (125, 125), r = 45 (the looser QCD window)
  R = circle (110, 105), r = 25 (the resolved region)
With samples.toml the weights are hh4b 10, qcd 100, ttbar 500 per event.

Run: .venv/bin/python yields/scripts/make_fixture.py
"""
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

OUT = Path(__file__).resolve().parent.parent / "tests" / "fixtures"

# (m1, m2, d_ens, passes the 4j3b path)
SAMPLES = {
    "hh4b": [
        (125.0, 125.0, 0.99999, True),   # E C (exactly 25 from (110, 105): not in R)
        (130.0, 128.0, 0.9999, True),    # E C (along 5.66, across 1.41)
        (140.0, 140.0, 0.5, True),       # C    (along 21.2)
        (110.0, 105.0, 0.9, False),      # R
        (60.0, 200.0, 0.2, True),        # none
    ],
    "qcd": [
        (125.0, 125.0, 0.1, True),       # E C
        (120.0, 131.0, 0.99995, True),   # E C (along 0.71, across 7.78)
        (100.0, 150.0, 0.3, True),       # C   (across 35.4)
        (160.0, 125.0, 0.6, False),      # C   (along 24.7)
        (200.0, 50.0, 0.9, True),        # none
        (126.0, 124.0, 0.95, True),      # E C R (24.84 from (110, 105))
    ],
    "ttbar": [
        (125.0, 126.0, 0.001, True),     # E C
        (170.0, 80.0, 0.5, True),        # none
    ],
}


def main():
    OUT.mkdir(parents=True, exist_ok=True)
    for name, events in SAMPLES.items():
        columns = {
            "event": pa.array(range(len(events)), pa.int64()),
            "m1": pa.array([e[0] for e in events], pa.float32()),
            "m2": pa.array([e[1] for e in events], pa.float32()),
            "d_ens": pa.array([e[2] for e in events], pa.float64()),
            "path_p4j3b": pa.array([e[3] for e in events], pa.bool_()),
        }
        if name == "ttbar":
            # A column only one sample has: the events view leaves it out.
            columns["n_top"] = pa.array([2] * len(events), pa.int32())
        pq.write_table(pa.table(columns), OUT / f"{name}.parquet")
        print(f"wrote {OUT / name}.parquet ({len(events)} events)")


if __name__ == "__main__":
    main()
