#!/usr/bin/env python3
"""Training speed of the toy ParT (training/part_mass_net.py) on this CPU: events/s of full
training steps (forward, the training losses, backward, AdamW), matmul FLOP per training event
(torch's FlopCounterMode; elementwise work is not counted), the fraction of the CPU's peak
that makes, and a profile of where the time goes.

    .venv/bin/python training/bench_part_training.py [--threads 1] [--batch-size 128] \
        [--peak-gflops 64] [--data /tmp/hh4b-train/part3/train_h1h2.npz]

--peak-gflops is one core's float32 peak (AVX2 with two FMA units: 32 FLOP per cycle, so 64
at 2 GHz); the fraction is of threads x that.
"""

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import torch
from torch.profiler import ProfilerActivity, profile
from torch.utils.flop_counter import FlopCounterMode

sys.path.insert(0, str(Path(__file__).resolve().parent))
from part_mass_net import MassParT  # noqa: E402
from train_part import TrainingData, losses  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--batch-size", type=int, default=128)
    ap.add_argument("--steps", type=int, default=6)
    ap.add_argument("--peak-gflops", type=float, default=64.0)
    ap.add_argument("--data", default="/tmp/hh4b-train/part3/train_h1h2.npz")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    with np.load(args.data) as z:
        batch = {k: torch.from_numpy(z[k][: args.batch_size]) for k in TrainingData.KEYS}
    for k in ("particle_truth", "particle_boson"):
        batch[k] = batch[k].long()
    model = MassParT()
    opt = torch.optim.AdamW(model.parameters(), 1e-3)

    def loss():
        nll, part, *_ = losses(model, batch, 1.0)
        return (nll + part).mean()

    def step():
        opt.zero_grad()
        loss().backward()
        opt.step()

    step()
    t0 = time.perf_counter()
    for _ in range(args.steps):
        step()
    per_s = args.batch_size * args.steps / (time.perf_counter() - t0)
    with FlopCounterMode(display=False) as flops:
        loss().backward()
    per_event = flops.get_total_flops() / args.batch_size
    fraction = per_s * per_event / (args.threads * args.peak_gflops * 1e9)
    print(f"threads {args.threads}, batch {args.batch_size}, 128 particles: {per_s:.1f} training events/s "
          f"({per_s / args.threads:.1f} per thread); {per_event / 1e6:.0f} MFLOP (matmul) per training event; "
          f"{100 * fraction:.1f}% of {args.threads} x {args.peak_gflops:.0f} GFLOP/s")
    with profile(activities=[ProfilerActivity.CPU]) as prof:
        step()
    print(prof.key_averages().table(sort_by="self_cpu_time_total", row_limit=12))


if __name__ == "__main__":
    main()
