#!/usr/bin/env python3
"""onnxruntime's side of `hh4b model-bench`: the same model, synthetic inputs of the same shapes.

Runs `--batch` items of `--n-pf` particles per call with `--threads` intra-op threads and prints
`ms_per_item = <value>` (wall time per item over `--iters` calls after one warm-up), the line
benches/part_vs_onnxruntime.sh reads. Inputs as hh4b's: masks 1, 4-vectors with E >= |p|,
features in [-2, 2].

    .venv/bin/python benches/model_bench_ort.py MODEL.onnx --n-pf 256 --batch 1 --threads 1
"""

import argparse
import time

import numpy as np
import onnxruntime as ort


def inputs(session: ort.InferenceSession, batch: int, n_pf: int) -> dict:
    rng = np.random.default_rng(1)
    feed = {}
    for i in session.get_inputs():
        c = i.shape[1]
        v = rng.uniform(-2.0, 2.0, (batch, c, n_pf)).astype(np.float32)
        if "mask" in i.name:
            v[:] = 1.0
        elif "vectors" in i.name and c == 4:
            v[:, 3] = np.sqrt((v[:, :3] ** 2).sum(axis=1)) + 0.1
        feed[i.name] = v
    return feed


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("model")
    ap.add_argument("--n-pf", type=int, default=128)
    ap.add_argument("--batch", type=int, default=1)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--iters", type=int, default=5)
    args = ap.parse_args()
    options = ort.SessionOptions()
    options.intra_op_num_threads = args.threads
    options.inter_op_num_threads = 1
    session = ort.InferenceSession(args.model, options, providers=["CPUExecutionProvider"])
    feed = inputs(session, args.batch, args.n_pf)
    session.run(None, feed)
    start = time.perf_counter()
    for _ in range(args.iters):
        session.run(None, feed)
    seconds = time.perf_counter() - start
    print(f"onnxruntime = {ort.__version__}")
    print(f"ms_per_item = {1e3 * seconds / (args.iters * args.batch):.3f}")


if __name__ == "__main__":
    main()
