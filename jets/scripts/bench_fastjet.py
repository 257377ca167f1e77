#!/usr/bin/env python3
"""Time per event of FastJet's clustering (C++, through python fastjet's SWIG interface) on the
particles of a Parquet file; the counterpart of `jets/examples/cluster_bench.rs`.

    .venv/bin/python jets/scripts/bench_fastjet.py FILE [ROUNDS]

The particle vectors are built before the clock starts: only ClusterSequence(particles, def)
and sorted_by_pt(inclusive_jets(pt_min)) (and the trimming Filter) are timed, best of ROUNDS,
in the thread's CPU time (as the Rust side: a shared machine's descheduled time is left out).
"""

import sys
import time

import fastjet._swig as fjs
import pyarrow.parquet as pq

COLUMNS = ["part_px", "part_py", "part_pz", "part_energy"]


def read(path):
    table = pq.read_table(path, columns=COLUMNS)
    cols = [table[c].to_pylist() for c in COLUMNS]
    return [fjs.vectorPJ([fjs.PseudoJet(*map(float, p)) for p in zip(*(c[r] for c in cols))])
            for r in range(table.num_rows)]


def best(events, rounds, work):
    t = float("inf")
    count = 0
    for _ in range(rounds):
        start = time.thread_time()
        count = sum(work(e) for e in events)
        t = min(t, time.thread_time() - start)
    return t / len(events) * 1e6, count


def main():
    path = sys.argv[1]
    rounds = int(sys.argv[2]) if len(sys.argv) > 2 else 5
    events = read(path)
    ak4 = fjs.JetDefinition(fjs.antikt_algorithm, 0.4)
    ak8 = fjs.JetDefinition(fjs.antikt_algorithm, 0.8)
    trimmer = fjs.Filter(fjs.JetDefinition(fjs.kt_algorithm, 0.2), fjs.SelectorPtFractionMin(0.03))

    def cluster(jet_def, pt_min):
        return lambda e: len(fjs.sorted_by_pt(fjs.ClusterSequence(e, jet_def).inclusive_jets(pt_min)))

    def trimmed(e):
        cs = fjs.ClusterSequence(e, ak8)  # must outlive the jets the Filter looks into
        jets = fjs.sorted_by_pt(cs.inclusive_jets(150.0))
        for j in jets:
            trimmer(j)
        return len(jets)

    t4, n4 = best(events, rounds, cluster(ak4, 15.0))
    t8, n8 = best(events, rounds, cluster(ak8, 150.0))
    t8t, _ = best(events, rounds, trimmed)
    print(f"fastjet ak4: {t4:.1f} us/event ({len(events)} events, {n4} jets)")
    print(f"fastjet ak8: {t8:.1f} us/event ({n8} jets)")
    print(f"fastjet ak8+trim: {t8t:.1f} us/event")


if __name__ == "__main__":
    main()
