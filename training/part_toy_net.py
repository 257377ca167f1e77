"""weaver network config of the toy event-level ParT (models/part_toy_seed*.onnx).

The paper's ParT (training/export_part.py) made small enough to train on one CPU thread:
19 particle features, embedding (64, 128, 64), pair embedding (16, 16, 16), 4 heads, 2
particle-attention blocks and 1 class-attention block, fc 128 with 10% dropout, 138 classes.
Inputs in the data config's order: pf_points (unused, as in weaver's ParT example), pf_features,
pf_vectors, pf_mask.
"""

import sys
from pathlib import Path

import torch
from weaver.nn.model.ParticleTransformer import ParticleTransformer

# weaver loads this file by path: its folder holds the architectures.
sys.path.insert(0, str(Path(__file__).resolve().parent))
from export_part import TOY  # noqa: E402


def build(n_features=19, n_classes=138, for_inference=False):
    return ParticleTransformer(
        input_dim=n_features,
        num_classes=n_classes,
        pair_input_dim=4,
        for_inference=for_inference,
        **TOY,
    )


class ParTWrapper(torch.nn.Module):
    def __init__(self, **kwargs):
        super().__init__()
        self.mod = build(**kwargs)

    @torch.jit.ignore
    def no_weight_decay(self):
        return {"mod.cls_token"}

    def forward(self, points, features, lorentz_vectors, mask):
        return self.mod(features, v=lorentz_vectors, mask=mask)


def get_model(data_config, **kwargs):
    model = ParTWrapper(
        n_features=len(data_config.input_dicts["pf_features"]),
        n_classes=138,
    )
    model_info = {
        "input_names": list(data_config.input_names),
        "input_shapes": {k: ((1,) + s[1:]) for k, s in data_config.input_shapes.items()},
        "output_names": ["softmax"],
        "dynamic_axes": {
            **{k: {0: "N", 2: "n_" + k.split("_")[0]} for k in data_config.input_names},
            "softmax": {0: "N"},
        },
    }
    return model, model_info


def get_loss(data_config, **kwargs):
    return torch.nn.CrossEntropyLoss()
