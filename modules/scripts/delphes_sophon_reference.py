#!/usr/bin/env python3
"""SophonAK4 on the stored jets of the Delphes example as the paper's ntupler runs it, with
uproot and onnxruntime.

    .venv/bin/pip install uproot awkward onnxruntime
    .venv/bin/python modules/scripts/delphes_sophon_reference.py \
        ../shared/data/delphes/events_delphes_higgs2p_example.root JetPUPPIAK8 \
        ../shared/models/sophonak4.onnx modules/tests/fixtures/delphes/sophon_reference.json

Independent of the Rust chain (DelphesSource's `jet_candidates` -> NtupleJets -> SophonAK4
with `constituent_order = "stored"`), written from NTUPLER.md section 5 and the ntupler's
OrtHelperSophonAK4: per jet, its particle-flow Constituents in stored order (not pT-sorted)
with |Eta| <= 5 and PT > 0, the first 128; each candidate's 4-vector from SetPtEtaPhiM of its
members (Eta is the member, quirk 1), the jet's energy likewise; the 17 features
(log pt, log E, log pt/jetPT, log E/jetE, dR as clip((x - a) b, +-5), charge, the five particle
kinds, tanh d0, d0err in [0, 1], tanh dz (dz from the first vertex, as part_dzval), dzerr in
[0, 1], deta = s (eta - eta_jet) with s the sign of eta_jet, dphi); zero-padded to 128 as the
ntupler pads; prob_b/c/l summed as MODELS.md. The example has no AK4 jets: its AK8 jets stand
in. None holds more than 128 candidates, so the scores are also made with the first 16 of each
jet (`prob_bcl_first16`), where the stored order decides which the model sees.
"""

import json
import math
import sys

import numpy as np
import onnxruntime as ort
import uproot

MAX = 128
TRANSFORMED = [(1.7, 0.7), (2.0, 0.7), (-4.7, 0.7), (-4.7, 0.7), (0.2, 4.0)]
B, C = range(0, 5), range(5, 10)
L = list(range(10, 18)) + list(range(24, 28)) + [31]


def p4(pt, eta, phi, m):
    pt = abs(pt)
    px, py, pz = pt * math.cos(phi), pt * math.sin(phi), pt * math.sinh(eta)
    p2 = px * px + py * py + pz * pz
    return px, py, pz, math.sqrt(p2 + m * m) if m >= 0 else math.sqrt(max(p2 - m * m, 0.0))


def wrap(x):
    return math.remainder(x, 2 * math.pi)


def jet_inputs(pf, vz, refs, jet, first=MAX):
    index = {int(u): k for k, u in enumerate(pf["fUniqueID"])}
    kept = [index[int(u)] for u in refs if int(u) in index]
    kept = [k for k in kept if abs(pf["Eta"][k]) <= 5 and pf["PT"][k] > 0][:first]
    if not kept:
        return None
    jpt, jeta, jphi, jm = (float(jet[c]) for c in ("PT", "Eta", "Phi", "Mass"))
    je = p4(jpt, jeta, jphi, jm)[3]
    sign = 1.0 if jeta > 0 else -1.0
    feats = np.zeros((17, MAX), np.float32)
    vecs = np.zeros((4, MAX), np.float32)
    mask = np.zeros((1, MAX), np.float32)
    for n, k in enumerate(kept):
        px, py, pz, e = p4(*(float(pf[c][k]) for c in ("PT", "Eta", "Phi", "Mass")))
        pt = math.hypot(px, py)
        deta = sign * (float(pf["Eta"][k]) - jeta)
        dphi = wrap(float(pf["Phi"][k]) - jphi)
        raw = [math.log(pt), math.log(e), math.log(pt / jpt), math.log(e / je), math.hypot(deta, dphi)]
        row = [min(max((x - a) * b, -5.0), 5.0) for x, (a, b) in zip(raw, TRANSFORMED)]
        q, pid = int(pf["Charge"][k]), int(pf["PID"][k])
        is_e, is_mu = abs(pid) == 11, abs(pid) == 13
        dz = float(pf["DZ"][k])
        dzval = dz - float(vz[0]) if dz != 0 and len(vz) else dz
        row += [q, float(q != 0 and not is_e and not is_mu), float(q == 0 and pid != 22),
                float(pid == 22), float(is_e), float(is_mu),
                math.tanh(float(pf["D0"][k])), min(max(float(pf["ErrorD0"][k]), 0.0), 1.0),
                math.tanh(dzval), min(max(float(pf["ErrorDZ"][k]), 0.0), 1.0), deta, dphi]
        feats[:, n] = row
        vecs[:, n] = (px, py, pz, e)
        mask[0, n] = 1.0
    return {"pf_features": feats[None], "pf_vectors": vecs[None], "pf_mask": mask[None]}


def main(path, collection, model, out_path):
    tree = uproot.open(path)["Delphes"]
    pf = {m: tree[f"ParticleFlowCandidate.{m}"].array(library="np")
          for m in ("PT", "Eta", "Phi", "Mass", "Charge", "PID", "D0", "DZ", "ErrorD0",
                    "ErrorDZ", "fUniqueID")}
    vz = tree["Vertex.Z"].array(library="np")
    jets = {m: tree[f"{collection}.{m}"].array(library="np") for m in ("PT", "Eta", "Phi", "Mass")}
    refs = tree[f"{collection}.Constituents"].array(library="np")
    session = ort.InferenceSession(model, providers=["CPUExecutionProvider"])
    over = sum(len(r) > MAX for event in refs for r in event)

    def scores(first):
        out = []
        for e in range(tree.num_entries):
            event = []
            for j in range(len(jets["PT"][e])):
                inputs = jet_inputs({m: pf[m][e] for m in pf}, vz[e], refs[e][j],
                                    {m: jets[m][e][j] for m in jets}, first)
                if inputs is None:
                    event.append([-1.0, -1.0, -1.0])
                    continue
                p = session.run(["softmax"], inputs)[0][0].astype(np.float64)
                event.append([float(p[list(B)].sum()), float(p[list(C)].sum()),
                              float(p[L].sum())])
            out.append(event)
        return out

    scores, first16 = scores(MAX), scores(16)
    with open(out_path, "w") as f:
        json.dump({"file": path.split("/")[-1], "collection": collection,
                   "jets_over_128": int(over), "prob_bcl": scores,
                   "prob_bcl_first16": first16}, f)
        f.write("\n")
    print(f"{sum(map(len, scores))} jets, {over} with more than {MAX} constituents")


if __name__ == "__main__":
    main(*sys.argv[1:5])
