#!/usr/bin/env python3
"""The ghost-matched jet flavours of the Delphes example, computed with uproot and FastJet.

    .venv/bin/pip install uproot awkward fastjet
    .venv/bin/python modules/scripts/delphes_ghost_reference.py \
        ../shared/data/delphes/events_delphes_higgs2p_example.root JetPUPPIAK8 \
        modules/tests/fixtures/delphes/ghost_reference.json

An implementation independent of the Rust one (`modules/src/io/delphes_source/ghost_flavour.rs`),
written from the paper's ntupler (`JetGhostMatching.h` of pku-hep-group/jetfree-hh4b @4a0b313,
NTUPLER.md section 5): the particle-flow constituents of every jet of the collection (their
4-vectors from PT, Eta, Phi, Mass) and the generator ghosts (Px..E times 1e-18: status-23
electrons, muons and hadronic taus; the last B and C hadrons of their chains; status-23 quarks
and gluons; all with PT > 0) clustered with FastJet's anti-kt R = 0.4; each jet takes the
nearest inclusive jet within dR < 0.2; hadronFlavor 5 / 4 / 0, partonFlavor by the ntupler's
labels. The example has no AK4 jets (JetPUPPI), so the fixture is made on its AK8 collection,
read as the source's `jets`: the algorithm is the same whichever jets it is given.
"""

import json
import math
import sys

import fastjet
import numpy as np
import uproot

GHOST_SCALE = 1e-18
LABELS = ["b", "bbar", "c", "cbar", "s", "sbar", "d", "dbar", "u", "ubar", "g",
          "em", "ep", "mm", "mp", "tauhm", "tauhp",
          "bbbar", "ccbar", "ssbar", "ddbar", "uubar", "gg", "epem", "mpmm", "tauhptauhm"]


def digit_is(pid, quark):
    a = abs(int(pid))
    return (a // 100) % 10 == quark or (a // 1000) % 10 == quark


def daughter_loop(gen, i):
    """for (d = D1; d <= D2; ++d) if (0 <= d < n)"""
    n = len(gen["PID"])
    return [d for d in range(int(gen["D1"][i]), int(gen["D2"][i]) + 1) if 0 <= d < n]


def final_state(gen, i):
    final = i
    while gen["D1"][final] >= 0:
        chain = next((d for d in daughter_loop(gen, final) if gen["PID"][d] == gen["PID"][i]),
                     None)
        if chain is None:
            break
        final = chain
    return final


def hadronic_tau(gen, i):
    return not any(abs(gen["PID"][d]) in (11, 13) for d in daughter_loop(gen, final_state(gen, i)))


def ghost_lists(gen):
    n = len(gen["PID"])
    pt_ok = [i for i in range(n) if gen["PT"][i] > 0]
    bs = [i for i in pt_ok if digit_is(gen["PID"][i], 5)
          and not any(digit_is(gen["PID"][d], 5) for d in daughter_loop(gen, i))]
    cs = [i for i in pt_ok if digit_is(gen["PID"][i], 4)
          and not any(digit_is(gen["PID"][d], 4) for d in daughter_loop(gen, i))]
    leptons = [i for i in pt_ok if gen["Status"][i] == 23
               and (abs(gen["PID"][i]) in (11, 13)
                    or (abs(gen["PID"][i]) == 15 and hadronic_tau(gen, i)))]
    partons = [i for i in pt_ok if gen["Status"][i] == 23
               and (1 <= abs(gen["PID"][i]) <= 6 or abs(gen["PID"][i]) == 21)]
    return {"lepton": leptons, "b": bs, "c": cs, "parton": partons}


def parton_label(gen, matched):
    ordered = sorted(matched, key=lambda i: -gen["PT"][i])
    if not ordered:
        return "Invalid"
    pid = [int(gen["PID"][i]) for i in ordered]
    if len(pid) >= 2:
        a, b = pid[0], pid[1]
        pairs = {11: "epem", 13: "mpmm", 15: "tauhptauhm", 5: "bbbar", 4: "ccbar", 3: "ssbar",
                 1: "ddbar", 2: "uubar"}
        if abs(a) == abs(b) and a * b < 0 and abs(a) in pairs:
            return pairs[abs(a)]
        if a == 21 and b == 21:
            return "gg"
    lead = pid[0]
    leptons = {11: ("em", "ep"), 13: ("mm", "mp"), 15: ("tauhm", "tauhp")}
    if abs(lead) in leptons:
        return leptons[abs(lead)][0 if lead > 0 else 1]
    quarks = {5: "b", 4: "c", 3: "s", 2: "u", 1: "d"}
    if lead == 21:
        return "g"
    if abs(lead) in quarks:
        return quarks[abs(lead)] + ("" if lead > 0 else "bar")
    return "Invalid"


def event_flavours(pf, gen, jets):
    index = {int(u): k for k, u in enumerate(pf["fUniqueID"])}
    inputs = []
    for j, refs in enumerate(jets["Constituents"]):
        for u in refs:
            k = index.get(int(u))
            if k is None:
                continue
            v = uproot_p4(pf, k)
            if v[0] == 0 and v[1] == 0 and not math.isfinite(v[2]):
                continue  # zero pT at |eta| = 999.9: no momentum, no direction
            pj = fastjet.PseudoJet(*v)
            pj.set_user_index(j)
            inputs.append(pj)
    ghosts = ghost_lists(gen)
    kinds = []
    for kind in ("lepton", "b", "c", "parton"):
        for i in ghosts[kind]:
            v = [float(gen[m][i]) * GHOST_SCALE for m in ("Px", "Py", "Pz", "E")]
            pj = fastjet.PseudoJet(*v)
            pj.set_user_index(-1 - len(kinds))
            kinds.append((kind, i))
            inputs.append(pj)
    sequence = fastjet.ClusterSequence(inputs, fastjet.JetDefinition(fastjet.antikt_algorithm, 0.4))
    reclustered = sequence.inclusive_jets()
    hadron, parton = [], []
    for eta, phi in zip(jets["Eta"], jets["Phi"]):
        best, best_dr = None, 999.0
        for g in reclustered:
            dphi = math.remainder(float(phi) - g.phi(), 2 * math.pi)
            dr = math.hypot(float(eta) - g.eta(), dphi)
            if dr < 0.2 and dr < best_dr:
                best, best_dr = g, dr
        if best is None:
            hadron.append(0)
            parton.append(-1)
            continue
        matched = [kinds[-1 - c.user_index()] for c in best.constituents() if c.user_index() < 0]
        has = {k for k, _ in matched}
        hadron.append(5 if "b" in has else 4 if "c" in has else 0)
        label = parton_label(gen, [i for k, i in matched if k in ("lepton", "parton")])
        parton.append(LABELS.index(label) if label in LABELS else -1)
    return hadron, parton


def uproot_p4(pf, k):
    """TLorentzVector::SetPtEtaPhiM of the candidate's members, in float64 (SetXYZM's energy)."""
    pt, eta, phi, m = (float(pf[c][k]) for c in ("PT", "Eta", "Phi", "Mass"))
    pt = abs(pt)
    px, py, pz = pt * math.cos(phi), pt * math.sin(phi), pt * math.sinh(eta)
    p2 = px * px + py * py + pz * pz
    return px, py, pz, math.sqrt(p2 + m * m) if m >= 0 else math.sqrt(max(p2 - m * m, 0.0))


def main(path, collection, out_path):
    tree = uproot.open(path)["Delphes"]
    pf = {m: tree[f"ParticleFlowCandidate.{m}"].array(library="np")
          for m in ("PT", "Eta", "Phi", "Mass", "fUniqueID")}
    gen = {m: tree[f"Particle.{m}"].array(library="np")
           for m in ("PID", "Status", "D1", "D2", "Px", "Py", "Pz", "E", "PT")}
    jets = {m: tree[f"{collection}.{m}"].array(library="np") for m in ("Eta", "Phi")}
    jets["Constituents"] = tree[f"{collection}.Constituents"].array(library="np")
    hadron, parton = [], []
    for e in range(tree.num_entries):
        h, p = event_flavours({m: pf[m][e] for m in pf}, {m: gen[m][e] for m in gen},
                              {m: jets[m][e] for m in jets})
        hadron.append(h)
        parton.append(p)
    with open(out_path, "w") as f:
        json.dump({"file": path.split("/")[-1], "collection": collection,
                   "hadron_flavour": hadron, "parton_flavour": parton}, f)
        f.write("\n")
    print("hadron", hadron)
    print("parton", parton)


if __name__ == "__main__":
    main(*sys.argv[1:4])
