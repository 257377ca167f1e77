#!/usr/bin/env python3
"""Measures exported toy ParT models on the test tensors (training/part_tensors.py) with
onnxruntime, one model or the average of several (as the ParTClassifier ensemble):

    .venv/bin/python training/part_eval.py models/part_toy_seed1.onnx [more.onnx ...] \
        [--data /tmp/hh4b-train/part3] [--json out.json]

Prints AUC of D (h1h2 vs QCD, vs ttbar), and for h1h2, toy hh4b and toy zz4b the max-bin and
score-weighted mean (m_lo, m_hi): medians, half the central 68 % of their distance to the gen
masses, and their correlation with the gen masses (h1h2).
"""

import argparse
import glob
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from part_mass_net import MASS_CELLS, N_MASS  # noqa: E402
from train_part import auc  # noqa: E402

INPUTS = ("pf_features", "pf_vectors", "pf_mask")
CENTRE_LO = 45.0 + 10.0 * np.array([c[0] for c in MASS_CELLS])
CENTRE_HI = 45.0 + 10.0 * np.array([c[1] for c in MASS_CELLS])


def scores(sessions, z):
    out = []
    for i in range(0, len(z["truth_label"]), 256):
        feed = {k: z[k][i:i + 256] for k in INPUTS}
        out.append(np.mean([s.run(["softmax"], feed)[0] for s in sessions], axis=0))
    return np.concatenate(out)


def masses(p):
    """Max-bin and score-weighted mean (m_lo, m_hi) from the 136 mass classes."""
    cells = p[:, :N_MASS]
    k = cells.argmax(1)
    w = cells / cells.sum(1, keepdims=True)
    return {"maxbin": np.stack([CENTRE_LO[k], CENTRE_HI[k]], 1), "mean": np.stack([w @ CENTRE_LO, w @ CENTRE_HI], 1)}


def main():
    import onnxruntime as ort

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("models", nargs="+")
    ap.add_argument("--data", default="/tmp/hh4b-train/part3")
    ap.add_argument("--json")
    args = ap.parse_args()
    opts = ort.SessionOptions()
    opts.intra_op_num_threads = 1
    sessions = [ort.InferenceSession(m, opts, providers=["CPUExecutionProvider"]) for m in args.models]
    res = {"models": args.models}
    p, gen = {}, {}
    for proc in ("h1h2", "qcd", "ttbar", "hh4b", "zz4b"):
        # test_PROC.npz and its further parts test_PROC_2.npz, ...
        files = sorted(glob.glob(f"{args.data}/test_{proc}.npz") + glob.glob(f"{args.data}/test_{proc}_*.npz"))
        if not files:
            sys.exit(f"no test_{proc}.npz in {args.data}")
        ps, gens = [], []
        for f in files:
            with np.load(f) as z:
                ps.append(scores(sessions, z))
                gens.append(np.sort(np.stack([z["gen_higgs1_mass"], z["gen_higgs2_mass"]], 1), 1))
        p[proc], gen[proc] = np.concatenate(ps), np.concatenate(gens)
    d = {k: v[:, :N_MASS].sum(1) for k, v in p.items()}
    res["auc_d_h1h2_vs_qcd"] = auc(d["h1h2"], d["qcd"])
    res["auc_d_h1h2_vs_ttbar"] = auc(d["h1h2"], d["ttbar"])
    res["auc_d_hh4b_vs_qcd"] = auc(d["hh4b"], d["qcd"])
    for proc in ("h1h2", "hh4b", "zz4b"):
        for name, m in masses(p[proc]).items():
            q16, q84 = np.percentile(m - gen[proc], [16, 84], axis=0)
            res[f"{proc}_{name}_median_gev"] = [round(float(x), 1) for x in np.median(m, 0)]
            res[f"{proc}_{name}_half68_gev"] = [round(float(x), 1) for x in (q84 - q16) / 2]
            if proc == "h1h2":
                res[f"{proc}_{name}_corr"] = [round(float(np.corrcoef(m[:, i], gen[proc][:, i])[0, 1]), 3) for i in (0, 1)]
    print(json.dumps(res, indent=1))
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=1))


if __name__ == "__main__":
    main()
