#!/usr/bin/env python3
"""Training speed of the toy ParT (training/part_mass_net.py) on this CPU: events/s of full
training steps as the training runs them (train_part.TrainingStep: forward, the training
losses, backward, gradient clipping, AdamW, the weights' moving average), matmul FLOP per training event
(torch's FlopCounterMode; elementwise work is not counted), the fraction of the CPU's peak
that makes, and a profile of where the time goes. Both pair embeddings in one run, in
alternating rounds: weaver's (PyTorch) and the fused kernel the training uses on a CPU
(training/pair_embed.c); the profile is of the fused one.

    .venv/bin/python training/bench_part_training.py [--threads 1] [--batch-size 32] \
        [--peak-gflops 64] [--data /tmp/hh4b-train/part3/train_h1h2.npz]

--peak-gflops is one core's float32 peak (AVX2 with two FMA units: 32 FLOP per cycle, so 64
at 2 GHz); the fraction is of threads x that.
"""

import argparse
import os
import gc
import sys
import time
from pathlib import Path

import numpy as np
import torch
from torch.profiler import ProfilerActivity, profile
from torch.utils.flop_counter import FlopCounterMode

sys.path.insert(0, str(Path(__file__).resolve().parent))
from part_mass_net import MassParT  # noqa: E402
from train_part import TrainingData, TrainingStep, keep_freed_memory, losses, optimizer  # noqa: E402


def main():
    keep_freed_memory()
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--batch-size", type=int, default=32, help="as training/train_part.sh's runs")
    ap.add_argument("--steps", type=int, default=6, help="timed steps per round")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--peak-gflops", type=float, default=64.0)
    ap.add_argument("--data", default="/tmp/hh4b-train/part3/train_h1h2.npz")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    with np.load(args.data) as z:
        batch = {k: torch.from_numpy(z[k][: args.batch_size]) for k in TrainingData.KEYS}
    for k in ("particle_truth", "particle_boson"):
        batch[k] = batch[k].long()
    variants = {"weaver's pair embedding": Variant(batch, fused=False), "fused pair embedding": Variant(batch, fused=True)}
    gc.freeze()
    times = {name: [] for name in variants}
    for _ in range(args.rounds):
        for name, variant in variants.items():
            times[name].append(variant.seconds_per_step(args.steps))
    # torch counts the products it runs, so the fused kernel's would be missed: both variants do
    # the same arithmetic, counted on weaver's
    per_event = variants["weaver's pair embedding"].matmul_flop() / args.batch_size
    for name, variant in variants.items():
        per_s = args.batch_size / sorted(times[name])[len(times[name]) // 2]
        fraction = per_s * per_event / (args.threads * args.peak_gflops * 1e9)
        rounds = ", ".join(f"{args.batch_size / t:.1f}" for t in times[name])
        print(f"{name}: threads {args.threads}, batch {args.batch_size}, 128 particles: {per_s:.1f} training events/s, median "
              f"({per_s / args.threads:.1f} per thread; rounds {rounds}); {per_event / 1e6:.0f} MFLOP (matmul) per "
              f"training event; {100 * fraction:.1f}% of {args.threads} x {args.peak_gflops:.0f} GFLOP/s")
    with profile(activities=[ProfilerActivity.CPU]) as prof:
        variants["fused pair embedding"].step()
    print(prof.key_averages().table(sort_by="self_cpu_time_total", row_limit=int(os.environ.get("ROWS", "12"))))


class Variant:
    """One model, its moving average and its optimizer on one batch, stepped as the training
    steps them (train_part.TrainingStep)."""

    def __init__(self, batch, fused):
        torch.manual_seed(0)
        self.batch = batch
        self.weights = torch.ones(len(batch["truth_label"]))
        self.model = MassParT(fused_pairs=fused)
        ema = MassParT(fused_pairs=fused)
        ema.load_state_dict(self.model.state_dict())
        self.train_step = TrainingStep(self.model, ema, optimizer(self.model, 1e-3), 1.0, 0.999)
        self.steps = 0
        self.step()  # warm up (and compile the kernel)

    def step(self):
        self.train_step(self.batch, self.weights, 1e-3, self.steps)
        self.steps += 1

    def seconds_per_step(self, steps):
        t0 = time.perf_counter()
        for _ in range(steps):
            self.step()
        return (time.perf_counter() - t0) / steps

    def matmul_flop(self):
        with FlopCounterMode(display=False) as flops:
            nll, part, *_ = losses(self.model, self.batch, 1.0)
            (nll + part).mean().backward()
        return flops.get_total_flops()


if __name__ == "__main__":
    main()
