#!/usr/bin/env python3
"""FastJet reference fixture for hh4b-jets (`jets/tests/fastjet_reference.rs` reads it).

Reads the first EVENTS toy events of each Parquet file made by `hh4b generate`, keeps their
particles (part_px, part_py, part_pz, part_energy as float32, exactly as the Rust test reads
them) in `jets/tests/fixtures/fastjet_particles.parquet`, and writes FastJet's jets of those
particles to `jets/tests/fixtures/fastjet_reference.json`:

- ak4: anti-kt R = 0.4, pT > 15 GeV (15 rather than the trigger's 30 so that softer jets,
  where clustering order matters most, are compared too; the trigger cuts at 30 downstream)
- ak8: anti-kt R = 0.8, pT > 150 GeV, with
  - sd_mass: fjcontrib SoftDrop(beta = 0, z_cut = 0.1, R0 = 0.8), grooming mode, scalar z,
    larger-pT recursion (through python fastjet's `exclusive_jets_softdrop_grooming` on the
    Cambridge/Aachen R = 1000 reclustering of the jet's constituents, which is what SoftDrop
    itself does), and
  - trimmed_mass: fastjet Filter(JetDefinition(kt, 0.2), SelectorPtFractionMin(0.03))
- ca8: Cambridge/Aachen R = 0.8, pT > 150; kt4: kt R = 0.4, pT > 15 (the other two algorithms)

Every jet: px, py, pz, e, pt, eta (pseudorapidity), phi (FastJet's phi(), in [0, 2pi)), m,
and its constituents as sorted indices into the event's particle list. Jets are
sorted_by_pt(inclusive_jets(pt_min)).

    hh4b generate --process hh4b -n 200 --seed 1 -o /tmp/hh4b.parquet
    hh4b generate --process ttbar -n 50 --seed 2 -o /tmp/ttbar.parquet
    .venv/bin/python jets/scripts/fastjet_reference.py /tmp/hh4b.parquet:200 /tmp/ttbar.parquet:50
"""

import argparse
import json
import os
import sys

import awkward as ak
import fastjet
import fastjet._swig as fjs
import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

COLUMNS = ["part_px", "part_py", "part_pz", "part_energy"]
HERE = os.path.dirname(os.path.abspath(__file__))
FIXTURES = os.path.join(HERE, "..", "tests", "fixtures")

# (name, algorithm, R, pT_min, substructure?)
COLLECTIONS = [
    ("ak4", fjs.antikt_algorithm, 0.4, 15.0, False),
    ("ak8", fjs.antikt_algorithm, 0.8, 150.0, True),
    ("ca8", fjs.cambridge_algorithm, 0.8, 150.0, False),
    ("kt4", fjs.kt_algorithm, 0.4, 15.0, False),
]


def read_events(specs):
    """The first n events of each 'file:n' spec, as one pyarrow table."""
    tables = []
    for spec in specs:
        path, _, n = spec.rpartition(":")
        table = pq.read_table(path, columns=["event", "process"] + COLUMNS)
        tables.append(table.slice(0, int(n)))
    return pa.concat_tables(tables)


def pseudojets(event):
    """Particles of one event as swig PseudoJets with user_index = particle index."""
    out = []
    for i, (px, py, pz, e) in enumerate(zip(*event)):
        p = fjs.PseudoJet(float(px), float(py), float(pz), float(e))
        p.set_user_index(i)
        out.append(p)
    return out


def describe(jet):
    """The fixture record of a jet."""
    return {
        "px": jet.px(), "py": jet.py(), "pz": jet.pz(), "e": jet.e(),
        "pt": jet.pt(), "eta": jet.eta(), "phi": jet.phi(), "m": jet.m(),
        "constituents": sorted(c.user_index() for c in jet.constituents()),
    }


def soft_drop_masses(jets):
    """m_SD of each jet (a list of constituent momentum arrays) via fjcontrib's SoftDrop."""
    if not jets:
        return []
    events = ak.Array([
        [{"px": p[0], "py": p[1], "pz": p[2], "E": p[3]} for p in jet] for jet in jets
    ])
    # C/A at the largest radius merges every constituent into one tree: SoftDrop's own
    # reclustering, so SoftDrop grooms this tree as it is.
    ca = fastjet.JetDefinition(fastjet.cambridge_algorithm, 1000.0)
    cs = fastjet.ClusterSequence(events, ca)
    sd = cs.exclusive_jets_softdrop_grooming(
        njets=1, beta=0.0, symmetry_cut=0.1, symmetry_measure="scalar_z", R0=0.8,
        recursion_choice="larger_pt",
    )
    return [float(m) for m in ak.to_numpy(sd.msoftdrop)]


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("inputs", nargs="+", help="FILE:N, a Parquet file and how many events")
    args = parser.parse_args()
    table = read_events(args.inputs)
    os.makedirs(FIXTURES, exist_ok=True)
    keep = pa.table({"event": table["event"], "process": table["process"],
                     **{c: table[c] for c in COLUMNS}})
    pq.write_table(keep, os.path.join(FIXTURES, "fastjet_particles.parquet"),
                   compression="zstd", compression_level=19, use_dictionary=False,
                   use_byte_stream_split=COLUMNS)

    columns = [table[c].to_pylist() for c in COLUMNS]
    trimmer = fjs.Filter(fjs.JetDefinition(fjs.kt_algorithm, 0.2), fjs.SelectorPtFractionMin(0.03))
    events = []
    sd_inputs = []  # constituents of every ak8 jet, in fixture order
    for row in range(table.num_rows):
        event = [col[row] for col in columns]
        particles = pseudojets(event)
        record = {"event": table["event"][row].as_py(), "process": table["process"][row].as_py()}
        for name, algorithm, radius, pt_min, substructure in COLLECTIONS:
            cs = fjs.ClusterSequence(particles, fjs.JetDefinition(algorithm, radius))
            jets = []
            for jet in fjs.sorted_by_pt(cs.inclusive_jets(pt_min)):
                rec = describe(jet)
                if substructure:
                    rec["trimmed_mass"] = trimmer(jet).m()
                    sd_inputs.append([[float(x[i]) for x in event] for i in rec["constituents"]])
                jets.append(rec)
            record[name] = jets
        events.append(record)
    for rec, m in zip((j for e in events for j in e["ak8"]), soft_drop_masses(sd_inputs)):
        rec["sd_mass"] = m
    out = {
        "fastjet": fjs.fastjet_version_string().strip(),
        "python_fastjet": fastjet.__version__,
        "inputs": args.inputs,
        "collections": {n: {"algorithm": a, "radius": r, "pt_min": p} for n, a, r, p, _ in COLLECTIONS},
        "events": events,
    }
    with open(os.path.join(FIXTURES, "fastjet_reference.json"), "w") as f:
        json.dump(out, f, separators=(",", ":"))
    n_jets = {n: sum(len(e[n]) for e in events) for n, *_ in COLLECTIONS}
    print(f"{len(events)} events, jets: {n_jets}", file=sys.stderr)


if __name__ == "__main__":
    main()
