#!/usr/bin/env python3
"""Rebuilds the paper's event-level ParT (random weights) with weaver-core and exports it to ONNX.

The architecture is the paper's (Supplementary Material, "ParT"): 19 particle features,
embedding (256, 1024, 256), pair embedding (64, 64, 64), 16 heads, 8 particle-attention blocks
and 2 class-attention blocks, fc 1024 with 10% dropout, 138 softmax outputs (about 9.4 M
parameters). `--tiny` builds the same graph small enough to commit as a test fixture
(embedding (32, 64, 32), pair embedding (16, 16, 16), 4 heads, 2 + 1 blocks, fc 64).

The ONNX file follows weaver's export: opset 14, inputs `pf_features [N, 19, n_pf]`,
`pf_vectors [N, 4, n_pf]`, `pf_mask [N, 1, n_pf]`, output `softmax [N, 138]`, with `N` and
`n_pf` dynamic; the legacy (TorchScript) exporter, as weaver-core 0.5.3 uses.

    .venv/bin/pip install torch weaver-core==0.5.3 onnx
    .venv/bin/python training/export_part.py --out part_paper_random.onnx
    .venv/bin/python training/export_part.py --tiny --out onnx/tests/fixtures/part/part_tiny.onnx

The weights are random (seeded): these models are for benchmarks and plumbing, they classify
nothing. In the tiny model the last layer's weights are enlarged so that its 138 outputs are
far from uniform, which makes the parity fixture sensitive to every input.
"""

import argparse

import torch
from weaver.nn.model.ParticleTransformer import ParticleTransformer


def architecture(embed, pair_embed, heads, layers, cls_layers, fc):
    """ParticleTransformer keyword arguments: embedding and pair-embedding widths, heads,
    particle- and class-attention blocks, and the width of the final layer (10% dropout)."""
    return dict(
        embed_dims=embed,
        pair_embed_dims=pair_embed,
        num_heads=heads,
        num_layers=layers,
        num_cls_layers=cls_layers,
        fc_params=[(fc, 0.1)],
    )


PAPER = architecture([256, 1024, 256], [64, 64, 64], 16, 8, 2, 1024)
# The backbone of the toy models of models/ (training/part_mass_net.py): small enough to train on a CPU.
TOY = architecture([64, 128, 64], [16, 16, 16], 4, 2, 1, 128)
TINY = architecture([32, 64, 32], [16, 16, 16], 4, 2, 1, 64)


def build(tiny: bool, n_features: int, n_classes: int) -> torch.nn.Module:
    model = ParticleTransformer(
        input_dim=n_features,
        num_classes=n_classes,
        pair_input_dim=4,
        for_inference=True,
        **(TINY if tiny else PAPER),
    )
    if tiny:
        with torch.no_grad():
            last = [m for m in model.modules() if isinstance(m, torch.nn.Linear)][-1]
            last.weight.mul_(4.0)
    return model.eval()


def export_onnx(model: torch.nn.Module, out, n_features: int) -> None:
    """Exports an inference-mode ParT as weaver does: opset 14, the legacy exporter, inputs
    pf_features / pf_vectors / pf_mask with dynamic N and n_pf, output softmax. Traced on a
    random batch drawn from the torch seed as it stands."""
    n, p = 2, 16
    x = torch.randn(n, n_features, p)
    v = torch.rand(n, 4, p) + 0.1
    v[:, 3] = v[:, :3].norm(dim=1) + 0.01
    mask = torch.ones(n, 1, p)
    names = ["pf_features", "pf_vectors", "pf_mask"]
    torch.onnx.export(
        model,
        (x, v, mask),
        str(out),
        input_names=names,
        output_names=["softmax"],
        dynamic_axes={**{k: {0: "N", 2: "n_pf"} for k in names}, "softmax": {0: "N"}},
        opset_version=14,
        dynamo=False,
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", required=True)
    ap.add_argument("--tiny", action="store_true")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--features", type=int, default=19)
    ap.add_argument("--classes", type=int, default=138)
    args = ap.parse_args()
    torch.manual_seed(args.seed)
    model = build(args.tiny, args.features, args.classes)
    n_params = sum(p.numel() for p in model.parameters())
    export_onnx(model, args.out, args.features)
    print(f"wrote {args.out}: {n_params} parameters")


if __name__ == "__main__":
    main()
