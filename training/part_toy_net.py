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


# The 136 mass classes: the upper triangle (lo <= hi, row-major) of the 16 x 16 grid of 10 GeV
# cells (models/part_toy_data_config.yaml); 136 = QCD, 137 = other.
N_CELLS = 16
MASS_CELLS = [(lo, hi) for lo in range(N_CELLS) for hi in range(lo, N_CELLS)]


def smoothed_targets(mass_sigma):
    """Row k: the training target of class k. A background class is its own one-hot row; a
    mass class spreads over its neighbouring cells with a Gaussian of `mass_sigma` cells in
    (m_lo, m_hi), mirrored across the diagonal because the pair is unordered."""
    n = len(MASS_CELLS)
    cells = torch.tensor(MASS_CELLS, dtype=torch.float64)
    d_same = ((cells[:, None, :] - cells[None, :, :]) ** 2).sum(-1)
    d_mirror = ((cells[:, None, :] - cells[None, :, [1, 0]]) ** 2).sum(-1)
    w = torch.exp(-d_same / (2 * mass_sigma**2)) + torch.exp(-d_mirror / (2 * mass_sigma**2))
    # the diagonal cells are their own mirror: do not count them twice
    w = torch.where(cells[None, :, 0] == cells[None, :, 1], w / 2, w)
    w = torch.where(w < 1e-4 * w.amax(1, keepdim=True), torch.zeros_like(w), w)
    targets = torch.eye(n + 2, dtype=torch.float64)
    targets[:n, :n] = w / w.sum(1, keepdim=True)
    return targets.float()


def flat_prior_weights(counts, max_weight):
    """Per-class event weights that give every mass class the same total weight (at most
    `max_weight` times an event's, so that a cell of a few events does not dominate), scaled so
    that the signal keeps its total; background classes weigh 1.

    The toy's h1h2 masses are flat when generated, but the 4j trigger keeps heavy pairs far
    more often (their jets are harder), so the trained-on cells are not flat: without these
    weights the network learns that prior and puts an event it cannot resolve at high masses.
    The paper's mass estimate needs the flat prior (its Neyman-Pearson argument)."""
    counts = torch.as_tensor(counts, dtype=torch.float64)
    n = len(MASS_CELLS)
    mass = counts[:n]
    w = (mass.sum() / (n * mass.clamp(min=1))).clamp(max=max_weight)
    w = w * mass.sum() / (w * mass).sum()
    return torch.cat([w, torch.ones(len(counts) - n, dtype=torch.float64)]).float()


class SmoothedMassLoss(torch.nn.Module):
    """Cross entropy against `smoothed_targets`: a prediction one cell away from the gen masses
    costs less than one far away, which gives the network the order of the mass cells that
    one-hot labels hide (136 classes of a few hundred events each). `mass_sigma = 0` is plain
    cross entropy.

    With `mass_regression > 0`, signal events add that weight times the smooth-L1 distance, in
    cells, between the score-weighted mean (m_lo, m_hi) of the 136 mass classes and their gen
    cell: a direct pull of the predicted mass distribution towards the gen masses.

    `class_weights` (one per class, e.g. `flat_prior_weights`) weigh each event by its class."""

    def __init__(self, mass_sigma, mass_regression=0.0, class_weights=None):
        super().__init__()
        n = len(MASS_CELLS)
        self.register_buffer("targets", smoothed_targets(mass_sigma) if mass_sigma > 0 else torch.eye(n + 2))
        self.register_buffer("cells", torch.tensor(MASS_CELLS, dtype=torch.float32))
        self.register_buffer("class_weights", torch.ones(n + 2) if class_weights is None else class_weights)
        self.mass_regression = mass_regression

    def forward(self, logits, label):
        n = len(MASS_CELLS)
        per_event = -(self.targets[label] * torch.log_softmax(logits, dim=1)).sum(1)
        if self.mass_regression > 0:
            signal = label < n
            w = torch.softmax(logits[:, :n], dim=1)
            pull = torch.nn.functional.smooth_l1_loss(w @ self.cells, self.cells[label.clamp(max=n - 1)], reduction="none").sum(1)
            per_event = per_event + self.mass_regression * torch.where(signal, pull, torch.zeros_like(pull))
        return (self.class_weights[label] * per_event).mean()


def get_loss(data_config, mass_sigma=0.0, mass_regression=0.0, class_counts_file=None, max_class_weight=20.0, **kwargs):
    weights = None
    if class_counts_file:
        import json

        weights = flat_prior_weights(json.loads(Path(class_counts_file).read_text()), float(max_class_weight))
    return SmoothedMassLoss(float(mass_sigma), float(mass_regression), weights)
