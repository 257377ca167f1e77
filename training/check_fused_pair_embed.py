#!/usr/bin/env python3
"""The fused pair embedding (training/fused_pair_embed.py) against weaver's own code: on real
training events and on events with padding, the attention bias, every parameter's gradient
(for a random upstream gradient) and the running statistics after a step must agree to float
rounding. Exits non-zero where they do not.

    .venv/bin/python training/check_fused_pair_embed.py [--data /tmp/hh4b-train/part3/train_h1h2.npz]
"""

import argparse
import copy
import sys
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
from fused_pair_embed import use_fused_pair_embed  # noqa: E402
from part_mass_net import MassParT  # noqa: E402

# Relative to the largest magnitude of each compared tensor: float32 sums over ~10^5 pairs in
# a different order, and libmvec's erf / exp, differ from PyTorch's by a few 1e-6.
TOLERANCE = 1e-4


def batches(path, n_events):
    with np.load(path) as z:
        vectors = torch.from_numpy(z["pf_vectors"][:n_events]).float()
        mask = torch.from_numpy(z["pf_mask"][:n_events]).float()
    yield "training events", vectors, mask
    # padding: event k keeps its first 5 + 17 k particles, one event keeps a single particle
    cut = mask.clone()
    for k in range(cut.shape[0]):
        cut[k, :, 5 + 17 * k :] = 0
    cut[-1, :, 1:] = 0
    yield "padded events", vectors * cut, cut


def compare(name, reference, fused, worst, scale=None):
    scale = scale or reference.abs().max().item() or 1.0
    diff = (reference - fused).abs().max().item() / scale
    worst[name] = max(worst.get(name, 0.0), diff)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--data", default="/tmp/hh4b-train/part3/train_h1h2.npz")
    ap.add_argument("--events", type=int, default=6)
    args = ap.parse_args()
    torch.manual_seed(0)
    ok = True
    for label, vectors, mask in batches(args.data, args.events):
        reference = MassParT(fused_pairs=False).part.pair_embed
        for p in reference.parameters():  # not the initial values: every parameter matters
            p.data.add_(0.1 * torch.randn_like(p))
        fused = copy.deepcopy(reference)
        use_fused_pair_embed(fused)
        reference.train()
        fused.train()
        y_ref = reference(vectors, mask=mask.bool())
        y_fused = fused(vectors, mask=mask.bool())
        dy = torch.randn_like(y_ref)
        (y_ref * dy).sum().backward()
        (y_fused * dy).sum().backward()
        worst = {}
        compare("attention bias", y_ref.detach(), y_fused.detach(), worst)
        for index, (module_ref, module_fused) in enumerate(zip(reference.embed, fused.embed)):
            # A bias just before a batch norm (the convolutions', and the first batch norm's
            # before the first convolution) has a gradient of 0 but for rounding, so each
            # gradient is compared on the scale of its module's largest.
            scale = max((p.grad.abs().max().item() for p in module_ref.parameters()), default=None)
            for (name, p_ref), p_fused in zip(module_ref.named_parameters(), module_fused.parameters()):
                compare(f"gradient of embed.{index}.{name}", p_ref.grad, p_fused.grad, worst, scale)
        for (name, b_ref), b_fused in zip(reference.named_buffers(), fused.buffers()):
            compare(f"buffer {name}", b_ref.float(), b_fused.float(), worst)
        print(f"{label}: {int(mask.sum())} particles")
        for name, diff in worst.items():
            flag = "" if diff <= TOLERANCE else "  <-- exceeds the tolerance"
            ok &= diff <= TOLERANCE
            print(f"  {name}: {diff:.1e}{flag}")
    if not ok:
        sys.exit(f"the fused pair embedding differs from weaver's by more than {TOLERANCE} (relative)")
    print(f"fused pair embedding == weaver's within {TOLERANCE} (relative)")


if __name__ == "__main__":
    main()
