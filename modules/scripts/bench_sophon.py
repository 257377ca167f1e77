#!/usr/bin/env python3
"""onnxruntime side of the SophonAK4 benchmark: jets/s on the same jets and thread count.

Same inputs as our tagger (features from sophon_reference.py) and the same batching: jets
sorted by their real constituent count, cut into batches of `--batch`, each padded to its
longest jet. `--helper` instead feeds one jet at a time padded to 128, as the published C++
helper does. Prints `jets_per_s = <value>`.
"""

import argparse
import json
import time

import numpy as np
import onnxruntime as ort

import sophon_reference as ref


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--jets", required=True)
    ap.add_argument("--model", required=True)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--batch", type=int, default=16)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--helper", action="store_true")
    args = ap.parse_args()
    with open(args.jets) as f:
        doc = json.load(f)
    items = []
    for j in doc["jets"]:
        parts = {c: np.asarray(j[c], np.int32 if c in ("part_charge", "part_pid") else np.float32)
                 for c in ref.RAW_COLUMNS}
        feats, vecs, _ = ref.features(parts, j["jet"])
        items.append((feats, vecs))
    opts = ort.SessionOptions()
    opts.intra_op_num_threads = args.threads
    opts.inter_op_num_threads = 1
    sess = ort.InferenceSession(args.model, opts, providers=["CPUExecutionProvider"])
    if args.helper:
        batches = [[i] for i in range(len(items))]
    else:
        order = sorted(range(len(items)), key=lambda i: (items[i][0].shape[1], i))
        batches = [order[k:k + args.batch] for k in range(0, len(order), args.batch)]
    feeds = []
    for b in batches:
        p = 128 if args.helper else max(items[i][0].shape[1] for i in b)
        f = np.zeros((len(b), 17, p), np.float32)
        v = np.zeros((len(b), 4, p), np.float32)
        m = np.zeros((len(b), 1, p), np.float32)
        for s, i in enumerate(b):
            n = items[i][0].shape[1]
            f[s, :, :n], v[s, :, :n], m[s, 0, :n] = items[i][0], items[i][1], 1.0
        feeds.append({"pf_features": f, "pf_vectors": v, "pf_mask": m})
    for feed in feeds:
        sess.run(["softmax"], feed)
    t = time.perf_counter()
    for _ in range(args.repeat):
        for feed in feeds:
            sess.run(["softmax"], feed)
    s = time.perf_counter() - t
    n = len(items) * args.repeat
    print(f"threads = {args.threads} batch = {'helper' if args.helper else args.batch} jets = {len(items)}")
    print(f"ms_per_jet = {1e3 * s / n:.4f}")
    print(f"jets_per_s = {n / s:.1f}")


if __name__ == "__main__":
    main()
