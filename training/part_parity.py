#!/usr/bin/env python3
"""Reference outputs of a ParT ONNX model from onnxruntime on fixed inputs, for the Rust parity test.

Makes a few events of different particle counts with plausible inputs (standardised-looking
features, massless-ish 4-vectors with E >= |p|, mask 1), runs onnxruntime on each event alone
at its own length, and writes one JSON file: the model's file name and, per event, its length,
the three inputs as flat channel-major lists (`[C, len]`) and the output probabilities.

    .venv/bin/python training/part_parity.py onnx/tests/fixtures/part/part_tiny.onnx \
        --out onnx/tests/fixtures/part/reference.json
    .venv/bin/python training/part_parity.py models/part_toy_seed1.onnx \
        --out onnx/tests/fixtures/part/reference_toy_seed1.json
"""

import argparse
import json
import zlib
from pathlib import Path

import numpy as np
import onnxruntime as ort

LENGTHS = [1, 2, 5, 9, 16, 23, 40]


def event(rng: np.random.Generator, n: int, n_features: int) -> dict:
    features = rng.normal(0.0, 1.0, (n_features, n)).astype(np.float32)
    pt = rng.exponential(5.0, n) + 0.5
    eta = rng.uniform(-2.5, 2.5, n)
    phi = rng.uniform(-np.pi, np.pi, n)
    mass = rng.uniform(0.0, 0.5, n)
    px, py, pz = pt * np.cos(phi), pt * np.sin(phi), pt * np.sinh(eta)
    energy = np.sqrt(px**2 + py**2 + pz**2 + mass**2)
    vectors = np.stack([px, py, pz, energy]).astype(np.float32)
    mask = np.ones((1, n), np.float32)
    return {"pf_features": features, "pf_vectors": vectors, "pf_mask": mask}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("model")
    ap.add_argument("--out", required=True)
    ap.add_argument("--seed", type=int, default=7)
    args = ap.parse_args()
    options = ort.SessionOptions()
    options.intra_op_num_threads = 1
    session = ort.InferenceSession(args.model, options, providers=["CPUExecutionProvider"])
    n_features = session.get_inputs()[0].shape[1]
    rng = np.random.default_rng(args.seed)
    events = []
    for n in LENGTHS:
        inputs = event(rng, n, n_features)
        feed = {k: v[None] for k, v in inputs.items()}
        (probs,) = session.run(None, feed)
        record = {"len": n}
        record.update({k: v.reshape(-1).tolist() for k, v in inputs.items()})
        record["softmax"] = probs[0].tolist()
        events.append(record)
    out = {
        "model": Path(args.model).name,
        # the Rust test of a committed model checks that the model is still this one
        "model_crc32": zlib.crc32(Path(args.model).read_bytes()),
        "onnxruntime": ort.__version__,
        "events": events,
    }
    Path(args.out).write_text(json.dumps(out))
    print(f"wrote {args.out}: {len(events)} events, {len(events[0]['softmax'])} outputs each")


if __name__ == "__main__":
    main()
