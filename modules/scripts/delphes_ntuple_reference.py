#!/usr/bin/env python3
"""The paper's ntuple columns of the Delphes example, computed with uproot and numpy.

    .venv/bin/pip install uproot awkward
    .venv/bin/python modules/scripts/delphes_ntuple_reference.py \
        ../shared/data/delphes/events_delphes_higgs2p_example.root \
        modules/tests/fixtures/delphes/ntuple_reference.json

An implementation independent of the Rust one (`modules/src/io/delphes_source/ntupler.rs`),
written from `shared/reference/NTUPLER.md` (sections 2-4 and 8): candidate selection, the
4-vectors from (PT, Eta, Phi, Mass), dz relative to the first vertex, deta/dphi/dr to the
candidates' sum, the sums, the truth Higgs pair, the b hadrons, the stored heavy bosons and
tops (genpart_*) and the process_index counted from them, part_fjlabel (the stored AK8 jet
whose Constituents refer to each candidate, matched by unique id; the last one wins) and the
stored AK8 jets (section 6: fj_pt/eta/phi/mass, fj_energy from SetPtEtaPhiM, fj_nparticles
counting the constituents that are candidates of the event, fj_sdmass / fj_trmass as
TLorentzVector::M of SoftDroppedP4[0] / TrimmedP4[0]), and gen_part_boson (which of the two
truth Higgs bosons each candidate's generator particles descend from, 3 for both: a path
ends at its first Higgs, whose copies lead up to the status-22 one; mothers are M1 and M2,
and between them, where M2 > M1, those that list the particle among their daughters D1..D2).
For each column: every
event's values (float64, before the f32 store) for the scalar columns and the particle columns
of the first two events, and per-event lengths and sums for the rest. The Rust test compares at
float precision.
"""

import json
import sys

import numpy as np
import uproot

sys.setrecursionlimit(100_000)  # particle_bosons follows the record's mothers recursively

HIGGS = (25, 35)


def set_pt_eta_phi_m(pt, eta, phi, m):
    """TLorentzVector::SetPtEtaPhiM: |pt|, and SetXYZM's E = sqrt(p2 + m2), or
    sqrt(max(p2 - m2, 0)) for a negative mass."""
    pt = np.abs(pt)
    px, py, pz = pt * np.cos(phi), pt * np.sin(phi), pt * np.sinh(eta)
    p2 = px * px + py * py + pz * pz
    e = np.where(m >= 0, np.sqrt(p2 + m * m), np.sqrt(np.maximum(p2 - m * m, 0)))
    return px, py, pz, e


def wrap(x):
    return (x + np.pi) % (2 * np.pi) - np.pi


def is_b_hadron(pid):
    a = abs(int(pid))
    return (a // 100) % 10 == 5 or (a // 1000) % 10 == 5


def from_higgs(gen, start):
    stack, pops = [[start]], 0
    n = len(gen["PID"])
    while stack:
        chain = stack.pop()
        pops += 1
        if pops > 1000:
            return 0
        here = chain[-1]
        if abs(gen["PID"][here]) in HIGGS:
            if len(chain) >= 2 and abs(gen["PID"][chain[-2]]) == 5:
                return 1
            continue
        m1, m2 = int(gen["M1"][here]), int(gen["M2"][here])
        mothers = []
        if 0 <= m1 < n:
            mothers.append(m1)
        if 0 <= m2 < n and m2 != m1:
            mothers.append(m2)
        for m in reversed(mothers):  # M1 is taken from the stack first
            if m not in chain:
                stack.append(chain + [m])
    return 0


def daughters(gen, i):
    n = len(gen["PID"])
    d1, d2 = int(gen["D1"][i]), int(gen["D2"][i])
    return [d for d in range(d1, max(d1, d2) + 1) if 0 <= d < n]


def final_copy(gen, i, visited):
    """Same-PID daughters followed to the last copy, each marked visited."""
    visited.add(i)
    while True:
        same = [d for d in daughters(gen, i) if gen["PID"][d] == gen["PID"][i] and d not in visited]
        if not same:
            return i
        i = same[0]
        visited.add(i)


def gen_parts(gen):
    """NTUPLER.md section 8 (GP:45-183): tops with b, W and the W's decay; Z/W/H final copies
    with their daughters; index order, visited particles skipped."""
    visited, stored = set(), []
    for i in range(len(gen["PID"])):
        if i in visited:
            continue
        a = abs(int(gen["PID"][i]))
        if a == 6:
            top = final_copy(gen, i, visited)
            stored.append(top)
            ds = daughters(gen, top)
            b = [d for d in ds if abs(gen["PID"][d]) == 5]
            w = [d for d in ds if abs(gen["PID"][d]) in (24, 37)]
            stored += b[:1]
            if w:
                stored.append(w[0])
                stored += daughters(gen, final_copy(gen, w[0], visited))
        elif a in (23, 24, 25, 35):
            last = final_copy(gen, i, visited)
            stored += [last] + daughters(gen, last)
    return stored


PROCESSES = {(0, 0, 0, 0): 0, (0, 1, 0, 0): 1, (0, 0, 1, 0): 2, (0, 0, 0, 1): 3,
             (0, 0, 0, 2): 4, (1, 0, 0, 0): 5, (0, 2, 0, 0): 10, (0, 1, 1, 0): 11,
             (0, 0, 2, 0): 12, (0, 1, 0, 1): 13, (0, 0, 1, 1): 14, (1, 1, 0, 0): 15,
             (1, 0, 1, 0): 16, (0, 1, 0, 2): 20, (0, 0, 1, 2): 21, (1, 0, 0, 2): 22,
             (2, 0, 0, 0): 100}


def process_index(gen, stored):
    pids = [abs(int(gen["PID"][i])) for i in stored]
    key = (sum(p in (25, 35) for p in pids), pids.count(24), pids.count(23), pids.count(6))
    return PROCESSES.get(key, -1)


def jet_labels(candidate_ids, jets):
    """The index of the last jet whose references hold each candidate's unique id, else -1."""
    owner = {}
    for j, refs in enumerate(jets):
        for uid in refs:
            owner[int(uid)] = j
    return np.array([owner.get(int(u), -1) for u in candidate_ids])


def groomed_mass(vectors):
    v = vectors[0]
    m2 = v["fE"] ** 2 - (v["fP"]["fX"] ** 2 + v["fP"]["fY"] ** 2 + v["fP"]["fZ"] ** 2)
    return -np.sqrt(-m2) if m2 < 0 else np.sqrt(m2)


def mothers(gen, i):
    """M1 and M2, and between them (M2 > M1) those whose daughters D1..D2 include i."""
    n = len(gen["PID"])
    m1, m2 = int(gen["M1"][i]), int(gen["M2"][i])
    ok = lambda m: 0 <= m < n  # noqa: E731
    out = [m for m in dict.fromkeys([m1, m2]) if ok(m)]
    if ok(m1) and ok(m2) and m2 > m1:
        out += [m for m in range(m1 + 1, m2) if i in daughters(gen, m)]
    return out


def particle_bosons(gen, pair):
    """Per generator particle, bit 1 / 2 for descending from gen_higgs1 / gen_higgs2."""
    n, memo = len(gen["PID"]), {}

    def bosons(i):
        if i in memo:
            return memo[i]
        memo[i] = 0  # a loop in a damaged record counts for nothing
        if abs(gen["PID"][i]) in HIGGS:
            j = i
            while (gen["Status"][j] != 22 and 0 <= gen["M1"][j] < n
                   and gen["PID"][gen["M1"][j]] == gen["PID"][j]):
                j = int(gen["M1"][j])
            memo[i] = {pair[0]: 1, pair[1]: 2}.get(j, 0) if pair else 0
            return memo[i]
        r = 0
        for m in mothers(gen, i):
            r |= bosons(m)
        memo[i] = r
        return r

    return [bosons(i) for i in range(n)]


def candidate_bosons(gen, particle_ids, refs, keep, pair):
    of = particle_bosons(gen, pair)
    index = {int(u): i for i, u in enumerate(particle_ids)}
    out = []
    for c in np.flatnonzero(keep):
        b = 0
        for u in refs[c]:
            if int(u) in index:
                b |= of[index[int(u)]]
        out.append(b)
    return np.array(out)


def fat_jet_columns(ak8, fat_jets, candidate_ids):
    pt, eta, phi, mass = (ak8[k].astype(np.float64) for k in ("PT", "Eta", "Phi", "Mass"))
    known = {int(u) for u in candidate_ids}
    return {
        "fj_sdmass": np.array([groomed_mass(j) for j in ak8["SoftDroppedP4[5]"]]),
        "fj_trmass": np.array([groomed_mass(j) for j in ak8["TrimmedP4[5]"]]),
        "fj_pt": pt, "fj_eta": eta, "fj_phi": phi, "fj_mass": mass,
        "fj_energy": set_pt_eta_phi_m(pt, eta, phi, mass)[3],
        "fj_nparticles": np.array([sum(int(u) in known for u in refs) for refs in fat_jets],
                                  dtype=np.float64),
    }


def event_columns(pf, vz, gen, fat_jets, particle_ids, particle_refs):
    pt, eta, phi, mass = (pf[k].astype(np.float64) for k in ("PT", "Eta", "Phi", "Mass"))
    keep = (np.abs(pf["Eta"]) <= 5) & (pf["PT"] > 0)
    pt, eta, phi, mass = pt[keep], eta[keep], phi[keep], mass[keep]
    px, py, pz, e = set_pt_eta_phi_m(pt, eta, phi, mass)
    s = np.array([px.sum(), py.sum(), pz.sum(), e.sum()])
    s_pt = np.hypot(s[0], s[1])
    s_eta = np.arcsinh(s[2] / s_pt)
    s_phi = np.arctan2(s[1], s[0])
    s_m2 = s[3] ** 2 - s[0] ** 2 - s[1] ** 2 - s[2] ** 2
    p_eta = np.arcsinh(pz / np.hypot(px, py))
    p_phi = np.arctan2(py, px)
    deta, dphi = p_eta - s_eta, wrap(p_phi - s_phi)
    dz = pf["DZ"][keep].astype(np.float64)
    dzval = np.where(dz != 0, dz - float(vz[0]), dz) if len(vz) else dz
    out = {
        "part_px": px, "part_py": py, "part_pz": pz, "part_energy": e, "part_mass": mass,
        "part_pt": pt, "part_eta": eta, "part_phi": phi,
        "part_d0val": pf["D0"][keep], "part_d0err": pf["ErrorD0"][keep], "part_dzval": dzval,
        "part_dzerr": pf["ErrorDZ"][keep], "part_deta": deta, "part_dphi": dphi,
        "part_dr": np.hypot(deta, dphi), "part_charge": pf["Charge"][keep],
        "part_pid": pf["PID"][keep],
        "part_fjlabel": jet_labels(pf["fUniqueID"][keep], fat_jets),
        "pfcand_sum_mass": np.sign(s_m2) * np.sqrt(abs(s_m2)), "pfcand_sum_HT": pt.sum(),
        "pfcand_sum_pt": s_pt, "pfcand_sum_eta": s_eta, "pfcand_sum_phi": s_phi,
        "pfcand_sum_energy": s[3],
    }
    higgs = [i for i in range(len(gen["PID"]))
             if abs(gen["PID"][i]) in HIGGS and gen["Status"][i] == 22][:2]
    out["gen_part_boson"] = candidate_bosons(gen, particle_ids, particle_refs, keep,
                                             higgs if len(higgs) == 2 else None)
    for k, name in enumerate(("gen_higgs1", "gen_higgs2")):
        for m, member in (("pt", "PT"), ("eta", "Eta"), ("phi", "Phi"), ("mass", "Mass")):
            out[f"{name}_{m}"] = float(gen[member][higgs[k]]) if len(higgs) == 2 else 0.0
    if len(higgs) == 2:
        v = sum(np.array([gen[c][i] for c in ("Px", "Py", "Pz", "E")], dtype=np.float64)
                for i in higgs)
        out["gen_dihiggs_mass"] = float(np.sqrt(v[3] ** 2 - v[0] ** 2 - v[1] ** 2 - v[2] ** 2))
        out["gen_dihiggs_HT"] = float(gen["PT"][higgs[0]]) + float(gen["PT"][higgs[1]])
    else:
        out["gen_dihiggs_mass"] = out["gen_dihiggs_HT"] = 0.0
    bs = []
    for i in range(len(gen["PID"])):
        if not (is_b_hadron(gen["PID"][i]) and gen["PT"][i] > 0):
            continue
        d1, d2 = int(gen["D1"][i]), int(gen["D2"][i])
        daughters = [d for d in range(d1, max(d1, d2) + 1) if 0 <= d < len(gen["PID"])]
        if any(is_b_hadron(gen["PID"][d]) for d in daughters):
            continue
        bs.append(i)
    for col, member in (("px", "Px"), ("py", "Py"), ("pz", "Pz"), ("energy", "E"),
                        ("mass", "Mass"), ("pt", "PT"), ("eta", "Eta"), ("phi", "Phi"),
                        ("charge", "Charge"), ("pid", "PID")):
        out[f"gen_bhadron_{col}"] = np.array([gen[member][i] for i in bs])
    out["gen_bhadron_fromhh"] = np.array([from_higgs(gen, i) for i in bs])
    stored = gen_parts(gen)
    for col, member in (("pt", "PT"), ("eta", "Eta"), ("phi", "Phi"), ("energy", "E"),
                        ("pid", "PID")):
        out[f"genpart_{col}"] = np.array([gen[member][i] for i in stored])
    out["process_index"] = process_index(gen, stored)
    return out


def main(path, out_path):
    tree = uproot.open(path)["Delphes"]
    pf_members = ["PT", "Eta", "Phi", "Mass", "Charge", "PID", "D0", "DZ", "ErrorD0", "ErrorDZ",
                  "fUniqueID"]
    gen_members = ["PID", "Status", "M1", "M2", "D1", "D2", "Px", "Py", "Pz", "E", "PT", "Eta",
                   "Phi", "Mass", "Charge"]
    pf = {m: tree[f"ParticleFlowCandidate.{m}"].array(library="np") for m in pf_members}
    gen = {m: tree[f"Particle.{m}"].array(library="np") for m in gen_members}
    vz = tree["Vertex.Z"].array(library="np")
    fat_jets = tree["JetPUPPIAK8.Constituents"].array(library="np")
    particle_ids = tree["Particle.fUniqueID"].array(library="np")
    particle_refs = tree["ParticleFlowCandidate.Particles"].array(library="ak")["refs"].to_list()
    ak8 = {m: tree[f"JetPUPPIAK8.{m}"].array(library="np") for m in ("PT", "Eta", "Phi", "Mass")}
    for m in ("SoftDroppedP4[5]", "TrimmedP4[5]"):
        ak8[m] = tree[f"JetPUPPIAK8.{m}"].array(library="ak").to_list()
    events = []
    for i in range(tree.num_entries):
        columns = event_columns({m: pf[m][i] for m in pf}, vz[i],
                                {m: gen[m][i] for m in gen}, fat_jets[i], particle_ids[i],
                                particle_refs[i])
        columns.update(fat_jet_columns({m: ak8[m][i] for m in ak8}, fat_jets[i],
                                       pf["fUniqueID"][i]))
        events.append(columns)
    columns = {}
    for name in events[0]:
        values = [np.atleast_1d(np.asarray(e[name], dtype=np.float64)) for e in events]
        scalar = np.ndim(events[0][name]) == 0
        columns[name] = {
            "scalar": bool(scalar),
            "lengths": [int(v.size) for v in values],
            "sums": [float(v.sum()) for v in values],
            "events": [[float(x) for x in v] for v in (values if scalar else values[:2])],
        }
    with open(out_path, "w") as f:
        json.dump({"file": path.split("/")[-1], "entries": tree.num_entries,
                   "columns": columns}, f, indent=1)
        f.write("\n")


if __name__ == "__main__":
    main(*sys.argv[1:3])
