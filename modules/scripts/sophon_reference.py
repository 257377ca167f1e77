#!/usr/bin/env python3
"""Reference SophonAK4 inputs and scores from onnxruntime, for the Rust parity tests.

Builds real-looking AK4 jets (fragmentation-like constituent pT sharing, a PUPPI-like particle
mix, displaced tracks in b and c jets), computes the 17 SophonAK4 features, the 4-vectors and the
mask exactly as ../shared/reference/MODELS.md describes, runs onnxruntime on them and writes one
JSON file holding, per jet: the raw constituents (float32, unsorted as a clustering would list
them), the jet kinematics (sum of the constituents), the features and vectors after sorting by
pT and truncating to 128, and the 32 output probabilities.

    .venv/bin/python modules/scripts/sophon_reference.py \
        --out modules/tests/fixtures/sophon/reference.json

`--jets-only` skips onnxruntime (used by the benchmark to write many jets quickly).
"""

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

MAX_CONSTITUENTS = 128
# (center, scale) of the five transformed features; clip ±5 (MODELS.md).
TRANSFORMED = [(1.7, 0.7), (2.0, 0.7), (-4.7, 0.7), (-4.7, 0.7), (0.2, 4.0)]
RAW_COLUMNS = [
    "part_px", "part_py", "part_pz", "part_energy", "part_charge", "part_pid",
    "part_d0val", "part_d0err", "part_dzval", "part_dzerr",
]

# (pid, charge sign, mass, share of particles): a PUPPI-like mix.
SPECIES = [
    (211, 1, 0.13957, 0.58),
    (22, 0, 0.0, 0.26),
    (130, 0, 0.49761, 0.10),
    (11, -1, 0.000511, 0.03),
    (13, -1, 0.10566, 0.03),
]


def wrap_phi(x):
    """Wraps an angle to (-pi, pi]."""
    x = math.fmod(x, 2 * math.pi)
    if x > math.pi:
        x -= 2 * math.pi
    elif x <= -math.pi:
        x += 2 * math.pi
    return x


def make_jet(rng, index):
    """One jet's constituents as float32 arrays, in an arbitrary (clustering) order."""
    flavour = ["b", "c", "l"][index % 3]
    pt_jet = 30.0 + rng.exponential(70.0)
    eta_jet = rng.uniform(-2.5, 2.5)
    phi_jet = rng.uniform(-math.pi, math.pi)
    n = int(np.clip(rng.gamma(3.0, 8.0), 2, 170))
    if index == 1:
        n = 150  # more than 128 constituents: truncation keeps the hardest
    if index == 2:
        phi_jet = 3.12  # constituents on both sides of the phi = ±pi seam
    if index == 3:
        n = 1
    shares = rng.dirichlet(np.full(n, 0.5))
    pts = np.maximum(shares * pt_jet, 0.05)
    spread = 0.05 + 0.1 * rng.random(n)
    deta = rng.normal(0.0, spread)
    dphi = rng.normal(0.0, spread)
    probs = np.array([s[3] for s in SPECIES])
    kinds = rng.choice(len(SPECIES), size=n, p=probs / probs.sum())
    cols = {c: np.zeros(n) for c in RAW_COLUMNS}
    for i in range(n):
        pid, qsign, mass, _ = SPECIES[kinds[i]]
        charge = 0
        if qsign != 0:
            charge = 1 if rng.random() < 0.5 else -1
            pid = pid * charge * (1 if pid == 211 else -1)
        eta = eta_jet + deta[i]
        phi = wrap_phi(phi_jet + dphi[i])
        pt = pts[i]
        px, py, pz = pt * math.cos(phi), pt * math.sin(phi), pt * math.sinh(eta)
        energy = math.sqrt(px * px + py * py + pz * pz + mass * mass)
        d0, d0err, dz, dzerr = 0.0, 0.0, 0.0, 0.0
        if charge != 0:
            d0err = 0.005 + 0.05 / math.sqrt(pt)
            dzerr = 0.008 + 0.06 / math.sqrt(pt)
            d0 = rng.normal(0.0, d0err)
            dz = rng.normal(0.0, dzerr)
            if flavour != "l" and rng.random() < (0.4 if flavour == "b" else 0.2):
                flight = rng.exponential(0.45 if flavour == "b" else 0.15)
                d0 += flight * (1 if rng.random() < 0.5 else -1)
                dz += 0.8 * flight * (1 if rng.random() < 0.5 else -1)
            if rng.random() < 0.02:
                d0err = 1.5  # the [0, 1] clip of the error features is exercised
        values = [px, py, pz, energy, charge, pid, d0, d0err, dz, dzerr]
        for c, v in zip(RAW_COLUMNS, values):
            cols[c][i] = v
    out = {}
    for c in RAW_COLUMNS:
        dtype = np.int32 if c in ("part_charge", "part_pid") else np.float32
        out[c] = cols[c].astype(dtype)
    return out


def jet_kinematics(parts):
    """The E-scheme jet: the float32 sum of its constituents (pt, eta, phi, energy, ...)."""
    px = float(np.sum(parts["part_px"].astype(np.float64)))
    py = float(np.sum(parts["part_py"].astype(np.float64)))
    pz = float(np.sum(parts["part_pz"].astype(np.float64)))
    e = float(np.sum(parts["part_energy"].astype(np.float64)))
    pt = math.hypot(px, py)
    eta = math.asinh(pz / pt)
    phi = math.atan2(py, px)
    mass = math.sqrt(max(e * e - px * px - py * py - pz * pz, 0.0))
    f = lambda x: float(np.float32(x))
    return {"px": f(px), "py": f(py), "pz": f(pz), "energy": f(e), "pt": f(pt),
            "eta": f(eta), "phi": f(phi), "mass": f(mass)}


def features(parts, jet, max_constituents=MAX_CONSTITUENTS):
    """17 features, 4 vectors and the mask, [C, n] float32, n = kept constituents."""
    px = parts["part_px"].astype(np.float64)
    py = parts["part_py"].astype(np.float64)
    pz = parts["part_pz"].astype(np.float64)
    e = parts["part_energy"].astype(np.float64)
    pt = np.hypot(px, py)
    keep = np.nonzero((pt > 0) & (e > 0))[0]
    eta_all = np.arcsinh(pz[keep] / pt[keep])
    keep = keep[np.abs(eta_all) <= 5.0]
    # pT descending, ties by position (a stable sort), then the hardest 128.
    order = keep[np.argsort(-pt[keep], kind="stable")][:max_constituents]
    px, py, pz, e, pt = px[order], py[order], pz[order], e[order], pt[order]
    charge = parts["part_charge"][order].astype(np.float64)
    pid = parts["part_pid"][order]
    eta = np.arcsinh(pz / pt)
    phi = np.arctan2(py, px)
    jeta, jphi = float(jet["eta"]), float(jet["phi"])
    sign = 1.0 if jeta > 0 else -1.0
    deta = sign * (eta - jeta)
    dphi = np.array([wrap_phi(p - jphi) for p in phi])
    raw5 = [np.log(pt), np.log(e), np.log(pt / float(jet["pt"])),
            np.log(e / float(jet["energy"])), np.hypot(deta, dphi)]
    rows = [np.clip((x - c) * s, -5.0, 5.0) for x, (c, s) in zip(raw5, TRANSFORMED)]
    is_e = np.abs(pid) == 11
    is_mu = np.abs(pid) == 13
    is_ph = pid == 22
    rows += [
        charge,
        ((charge != 0) & ~is_e & ~is_mu).astype(np.float64),
        ((charge == 0) & ~is_ph).astype(np.float64),
        is_ph.astype(np.float64),
        is_e.astype(np.float64),
        is_mu.astype(np.float64),
        np.tanh(parts["part_d0val"][order].astype(np.float64)),
        np.clip(parts["part_d0err"][order].astype(np.float64), 0.0, 1.0),
        np.tanh(parts["part_dzval"][order].astype(np.float64)),
        np.clip(parts["part_dzerr"][order].astype(np.float64), 0.0, 1.0),
        deta,
        dphi,
    ]
    feats = np.stack(rows).astype(np.float32)
    vecs = np.stack([px, py, pz, e]).astype(np.float32)
    return feats, vecs, order


def make_jets(n_jets, seed):
    """`n_jets` jets (raw constituents and jet kinematics) from a fixed seed."""
    rng = np.random.default_rng(seed)
    jets = []
    for i in range(n_jets):
        parts = make_jet(rng, i)
        jets.append({"jet": jet_kinematics(parts), "parts": parts})
    return jets


def padded_inputs(feats, vecs, length):
    """One jet's model inputs zero-padded to `length` particles (batch of 1)."""
    n = feats.shape[1]
    f = np.zeros((1, 17, length), np.float32)
    v = np.zeros((1, 4, length), np.float32)
    m = np.zeros((1, 1, length), np.float32)
    f[0, :, :n], v[0, :, :n], m[0, 0, :n] = feats, vecs, 1.0
    return {"pf_features": f, "pf_vectors": v, "pf_mask": m}


def to_json(jets, session):
    """The fixture document; runs the model when a session is given."""
    out = []
    for item in jets:
        parts, jet = item["parts"], item["jet"]
        entry = {"jet": jet}
        entry.update({c: parts[c].tolist() for c in RAW_COLUMNS})
        if session is not None:
            feats, vecs, order = features(parts, jet)
            probs = session.run(["softmax"], padded_inputs(feats, vecs, MAX_CONSTITUENTS))[0][0]
            entry["order"] = order.tolist()
            entry["features"] = feats.tolist()
            entry["vectors"] = vecs.tolist()
            entry["probs"] = [float(p) for p in probs]
        out.append(entry)
    return {"max_constituents": MAX_CONSTITUENTS, "raw_columns": RAW_COLUMNS, "jets": out}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", default=str(Path(__file__).resolve().parents[3] / "shared/models/sophonak4.onnx"))
    ap.add_argument("--out", required=True)
    ap.add_argument("--n-jets", type=int, default=48)
    ap.add_argument("--seed", type=int, default=20250815)
    ap.add_argument("--jets-only", action="store_true")
    args = ap.parse_args()
    jets = make_jets(args.n_jets, args.seed)
    session = None
    if not args.jets_only:
        import onnxruntime as ort

        opts = ort.SessionOptions()
        opts.intra_op_num_threads = 1
        session = ort.InferenceSession(args.model, opts, providers=["CPUExecutionProvider"])
    doc = to_json(jets, session)
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    with open(args.out, "w") as f:
        json.dump(doc, f, separators=(",", ":"))
    print(f"wrote {len(jets)} jets to {args.out}", file=sys.stderr)


if __name__ == "__main__":
    main()
