#!/usr/bin/env python3
"""Expected values of the Delphes example file's branches, read by uproot (an independent reader).

    .venv/bin/pip install uproot awkward
    .venv/bin/python rootio/scripts/delphes_reference.py \
        ../shared/data/delphes/events_delphes_higgs2p_example.root \
        rootio/tests/data/delphes_reference.json

For every branch listed below: the number of values of each event, the sum of each event's
values in float64 taken in order (so a reader that decodes one value differently gives a
different sum), and the first values of event 0 as they are; for the TRefArray members, each
event's objects, references and sum of unique ids, and the first object's ids. The Rust test
(`rootio/src/tests.rs`) reads the file with `RootTree` and compares all three; the file itself
is not committed (it is the project's shared input, `../shared/data/delphes/`).
"""

import json
import sys

import numpy as np
import uproot

COLLECTIONS = {
    "ParticleFlowCandidate": [
        "PT", "Eta", "Phi", "E", "Mass", "Charge", "PID", "D0", "DZ", "ErrorD0", "ErrorDZ",
        "CtgTheta", "fUniqueID",
    ],
    "Particle": ["PID", "Status", "M1", "M2", "D1", "D2", "Px", "Py", "Pz", "E", "PT", "Eta",
                 "Phi", "Mass", "Charge"],
    "Vertex": ["Z", "SumPT2", "Index"],
    "JetPUPPIAK8": ["PT", "Eta", "Phi", "Mass"],
    "Event": ["Number", "Weight"],
    "Weight": ["Weight"],
}
FIRST = 8
# TRefArray members: per event, the number of objects, the number of references, the sum of
# the unique ids, and the ids of event 0's first object. Vertex.Constituents spans 4 baskets.
REF_ARRAYS = ["ParticleFlowCandidate.Particles", "JetPUPPIAK8.Constituents",
              "GenJetAK8.Particles", "Vertex.Constituents"]
# TLorentzVector members: arrays of five per jet (the groomed jets and their subjets) and one.
LORENTZ = ["JetPUPPIAK8.SoftDroppedP4[5]", "JetPUPPIAK8.TrimmedP4[5]",
           "GenJetAK8.SoftDroppedJet"]


def components(vectors):
    """x, y, z, t of each TLorentzVector of an object (one vector or an array of them), from
    awkward's lists of records."""
    vectors = [vectors] if isinstance(vectors, dict) else vectors
    return [float(c) for v in vectors
            for c in (v["fP"]["fX"], v["fP"]["fY"], v["fP"]["fZ"], v["fE"])]


def describe(values):
    """Per-event lengths and float64 sums in order, and the first values of event 0."""
    lengths, sums = [], []
    for event in values:
        event = np.asarray(event)
        lengths.append(int(event.size))
        total = 0.0
        for v in event.astype(np.float64):
            total += float(v)
        sums.append(total)
    first = np.asarray(values[0])[:FIRST]
    return {"lengths": lengths, "sums": sums, "first": [v.item() for v in first],
            "dtype": str(np.asarray(values[0]).dtype)}


def main(path, out):
    tree = uproot.open(path)["Delphes"]
    expected = {"file": path.split("/")[-1], "entries": tree.num_entries, "branches": {}}
    for collection, members in COLLECTIONS.items():
        size = tree[f"{collection}_size"].array(library="np")
        expected["branches"][f"{collection}_size"] = describe([[n] for n in size])
        for member in members:
            name = f"{collection}.{member}"
            values = tree[name].array(library="ak")
            expected["branches"][name] = describe([np.asarray(v) for v in values])
    expected["ref_arrays"] = {}
    for name in REF_ARRAYS:
        refs = tree[name].array(library="ak")["refs"]
        expected["ref_arrays"][name] = {
            "objects": [len(e) for e in refs],
            "references": [sum(len(o) for o in e) for e in refs],
            "id_sums": [int(sum(int(i) for o in e for i in o)) for e in refs],
            "first": [int(i) for i in refs[0][0]] if len(refs[0]) else [],
        }
    expected["lorentz_vectors"] = {}
    for name in LORENTZ:
        events = tree[name].array(library="ak").to_list()
        objects = [[components(o) for o in e] for e in events]
        sums = []
        for e in objects:
            total = 0.0
            for o in e:
                for c in o:
                    total += c
            sums.append(total)
        expected["lorentz_vectors"][name] = {
            "objects": [len(e) for e in objects],
            "sums": sums,
            "first": objects[0][0] if objects[0] else [],
        }
    with open(out, "w") as f:
        json.dump(expected, f, indent=1)
        f.write("\n")


if __name__ == "__main__":
    main(*sys.argv[1:3])
