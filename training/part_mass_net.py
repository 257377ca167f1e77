"""The toy event-level ParT with a mass readout (models/part_toy_seed*.onnx).

weaver's `ParticleTransformer` (the toy size of export_part.TOY) is the backbone; on top of it:
- an event head (the ParT's own class attention and fc) with three classes: signal, QCD, other;
- a boson head: each particle's probability b to come from a boson's decay quarks;
- four clusters, one per decay quark: the first anchor is the particle with the largest b x pT,
  each next one the largest of b x pT away from the anchors before it (times
  1 - exp(-Delta R^2 / (2 x 0.4^2)) per anchor, and 0 for an anchor itself; a tie goes to the
  first particle); a particle's weight in cluster k is b^2
  times the softmax over the four anchors of -Delta R^2 / tau^2 (tau learnt, in eta-phi from
  `pf_vectors`); the clusters' four-vectors are these weighted sums of `pf_vectors`;
- the three pairings of the four clusters into two bosons, each with the invariant masses of
  its two pairs; a small network of those masses and transverse momenta weighs the pairings
  (softmax over three);
- the mass likelihood: each mass's probability over the 16 cells of 10 GeV in [40, 200] GeV is
  a Gaussian of learnt width integrated over the cell; a pairing gives the 136 unordered cell
  pairs p(i, j) = p_A(i) p_B(j) + p_A(j) p_B(i) (i < j; p_A(i) p_B(i) on the diagonal), and
  the readout is the pairings' weighted sum, normalised over the 136;
- in training only, a parton head: for two particles, the probability that they come from the
  same quark (a logistic function of the distance between their embeddings), an auxiliary
  target for the backbone;
- outside training, the pair features and the readout (its distances, cluster sums and cell
  probabilities) take their differences of nearly equal numbers in float64
  (`use_stable_pair_features`, `MassParT.exact_dtype`), so that torch, onnxruntime and tract
  compute the same function of the float32 inputs.

The exported model keeps the paper's contract: inputs pf_features [N, 19, n_pf],
pf_vectors [N, 4, n_pf], pf_mask [N, 1, n_pf], output softmax [N, 138] =
(p_signal p(i, j) for the 136 mass classes, p_QCD, p_other), so D = p_signal.

Why: a network whose inputs are logs and angles has no linear access to four-momenta, and from
one label per event it learns to add up the right particles only after far more events than a
CPU can show it (models/README.md). With the masses computed from the particles it chooses,
the network has to learn which particles come from the bosons and how the four quarks pair up,
and training supervises the first particle by particle from the toy's truth
(`gen_part_parton`, `gen_parton_mother`), in training only: the exported model needs none.
Why geometric clusters: the quark of a particle is a local question that angles answer for
the energetic particles; a learnt "same quark" head (the parton head) reached only 48 % vs 15 %
mean probability for same vs different quarks after 200 000 events, too soft to separate four
clusters, so it stays an auxiliary target. The pairing weights keep the ambiguity of the
pairing in the likelihood rather than in a soft average of wrong pairs.
"""

import math
import sys
from pathlib import Path

import torch
from torch import nn
from weaver.nn.model.ParticleTransformer import ParticleTransformer

sys.path.insert(0, str(Path(__file__).resolve().parent))
from export_part import TOY  # noqa: E402
from fused_pair_embed import use_fused_pair_embed  # noqa: E402

N_CELLS = 16
CELL_EDGES = [40.0 + 10.0 * k for k in range(N_CELLS + 1)]
# The 136 mass classes: the upper triangle (lo <= hi, row-major) of the 16 x 16 grid of cells
# (models/part_toy_data_config.yaml); 136 = QCD, 137 = other.
MASS_CELLS = [(lo, hi) for lo in range(N_CELLS) for hi in range(lo, N_CELLS)]
N_MASS = len(MASS_CELLS)
# Width of the particle embeddings the parton head compares.
PAIR_HEAD_DIM = 32
# The decay quarks of the two bosons, one cluster each, and the three ways to pair them.
N_CLUSTERS = 4
PAIRINGS = [((0, 1), (2, 3)), ((0, 2), (1, 3)), ((0, 3), (1, 2))]
# Once an anchor is chosen, particles within about this Delta R of it are not chosen again.
ANCHOR_RADIUS = 0.4


def pair_matrix():
    """[256, 136]: sums the ordered cell pairs (i, j) of the outer product p_A p_B^T into the
    unordered mass classes."""
    m = torch.zeros(N_CELLS * N_CELLS, N_MASS)
    for k, (lo, hi) in enumerate(MASS_CELLS):
        m[lo * N_CELLS + hi, k] = 1.0
        m[hi * N_CELLS + lo, k] = 1.0
    return m


def channels_last_pair_mlp(pair_embed):
    """Runs a weaver `PairEmbed`'s MLP (BatchNorm1d, 1x1 Conv1d, GELU over the pairs) on
    [pairs, channels] instead of [1, channels, pairs]: the same parameters and the same
    arithmetic (batch norm takes its statistics over the pairs either way), about twice as
    fast in training on a CPU, where a 1x1 convolution over millions of pairs falls back to
    PyTorch's slow im2col path and the strided batch norm is memory-bound. Inference and the
    ONNX export (the dense path) are untouched."""
    embed = pair_embed.embed

    def embed_pairs(x, uu):
        assert uu is None, "the toy ParT has no extra pair inputs"
        y = x[0].T
        for layer in embed:
            if isinstance(layer, nn.Conv1d):
                y = nn.functional.linear(y, layer.weight[:, :, 0], layer.bias)
            else:
                y = layer(y)
        return y.T[None]

    pair_embed._embed_pairs = embed_pairs


def use_stable_pair_features(pair_embed):
    """Makes a weaver `PairEmbed` with the four symmetric 'pp' pair features (ln kT, ln z,
    ln Delta R, ln m^2 of each particle pair) compute them, outside training, by
    `stable_pair_features`: the same functions of the inputs, rounded so that every runtime
    gets the same numbers. Training keeps its own pass (training/pair_embed.c on a CPU,
    weaver's code elsewhere): the difference is float32 rounding.

    Why: ln m^2 and ln Delta R of a nearly collinear pair are logs of differences of nearly
    equal float32 numbers (E^2 - |p|^2, and rapidities and azimuths a unit in the last place
    apart): on pairs 1e-4 apart in eta and phi weaver's float32 code is 0.087 off in ln Delta R
    and 12 in ln m^2 against the same code in float64, and two runtimes that order the same
    float32 arithmetic differently get different numbers (models/README.md "Inputs without
    cancellation")."""
    if not (pair_embed.is_symmetric and not pair_embed.remove_self_pair and pair_embed.pairwise_lv_dim == 4
            and pair_embed.pairwise_input_dim == 0):
        raise ValueError("stable pair features are the four symmetric 'pp' features with self pairs")
    training_forward = pair_embed.forward

    def forward(x, uu=None, mask=None):
        if pair_embed.training:
            return training_forward(x, uu=uu, mask=mask)
        # weaver's dense symmetric path, with the per-particle part of the features taken
        # once per particle before the pairs are gathered (weaver gathers the four-vectors and
        # hands pairs to `pairwise_lv_fts`, which would repeat it per pair in float64)
        batch, _, n = x.shape
        i, j = pair_embed.tril_indices_fn(n, n, offset=0, device=x.device)
        k = particle_kinematics(x)
        features = stable_pair_features([t[:, :, i] for t in k], [t[:, :, j] for t in k])
        # weaver's MLP itself: `_embed_pairs` may be channels_last_pair_mlp's, made for one
        # row of pairs (training), not for [N, 4, pairs]
        elements = pair_embed.embed(features)
        y = elements.new_zeros(batch, pair_embed.out_dim, n, n)
        y[:, :, i, j] = elements
        y[:, :, j, i] = elements
        return y

    pair_embed.forward = forward


def particle_kinematics(v):
    """Four-vectors [N, 4, P] (px, py, pz, E; float32) -> the tensors `stable_pair_features`
    reads of each particle: the four-vector and weaver's rapidity 0.5 ln(1 + 2 pz / (E - pz))
    in float64, pT in the inputs' type and the unit transverse direction (ux, uy) in float64;
    a particle of pT 0 (padding) points along x, as weaver's atan2(0, 0) = 0 makes it."""
    dtype, v = v.dtype, v.double()
    px, py, pz, energy = v.split((1, 1, 1, 1), dim=1)
    pt = (px**2 + py**2).sqrt()
    rapidity = 0.5 * torch.log(1 + (2 * pz) / (energy - pz).clamp(min=1e-20))
    moving = pt > 0
    safe = pt.clamp(min=1e-300)
    direction = torch.cat([torch.where(moving, px / safe, torch.ones_like(px)), torch.where(moving, py / safe, torch.zeros_like(py))], dim=1)
    return v, pt.to(dtype), rapidity, direction


def stable_pair_features(ki, kj, eps=1e-8):
    """weaver's `pairwise_lv_fts_pp` with four outputs, [N, 4, pairs] in the type of pT, from the
    `particle_kinematics` of each pair's two particles. The differences of nearly equal numbers
    are taken in float64: m^2 = (E_i + E_j)^2 - |p_i + p_j|^2, the rapidity difference, and
    Delta phi = 2 atan(|u_i - u_j| / |u_i + u_j|) from the transverse directions instead of a
    difference of two atan2; what follows (the atan, Delta R, kT, z and the logs) is well
    conditioned and runs in the type of pT, float32 (onnxruntime has no float64 Atan)."""
    (vi, pti, rapi, ui), (vj, ptj, rapj, uj) = ki, kj
    minkowski = torch.tensor([-1.0, -1.0, -1.0, 1.0], dtype=vi.dtype, device=vi.device).view(1, 4, *[1] * (vi.dim() - 2))
    m2 = ((vi + vj) ** 2 * minkowski).sum(dim=1, keepdim=True)
    chord2 = ((ui - uj) ** 2).sum(dim=1, keepdim=True)
    across2 = ((ui + uj) ** 2).sum(dim=1, keepdim=True)
    half_tan = (chord2 / across2.clamp(min=1e-60)).sqrt()
    m2, drap, half_tan = (t.to(pti.dtype) for t in (m2, rapi - rapj, half_tan))
    dphi = 2.0 * torch.atan(half_tan)
    delta = (drap**2 + dphi**2).sqrt()
    ptmin = torch.minimum(pti, ptj)
    lnkt = torch.log((ptmin * delta).clamp(min=eps))
    lnz = torch.log((ptmin / (pti + ptj).clamp(min=eps)).clamp(min=eps))
    lndelta = torch.log(delta.clamp(min=eps))
    lnm2 = torch.log(m2.clamp(min=eps))
    return torch.cat([lnkt, lnz, lndelta, lnm2], dim=1)


def normal_cdf(x):
    """The standard normal distribution function, to 1.2e-7 of itself in the lower tail too
    (in float64): Phi(x) = erfc(-x / sqrt 2) / 2 with Numerical Recipes' erfc (2nd ed.,
    section 6.2, `erfcc`), in the graph's own arithmetic. Why: ONNX has Erf but no Erfc, and
    0.5 (1 + erf(x)) in float32 keeps no digit of Phi below about 1e-7; a readout mass 60 GeV
    above the grid made the upper cells' probabilities differences of such values, and torch
    and onnxruntime then differed by up to 1.8e-4 (models/README.md "Inputs without
    cancellation")."""
    z = x.abs() / math.sqrt(2.0)
    t = 1.0 / (1.0 + 0.5 * z)
    poly = 0.17087277
    for c in (-0.82215223, 1.48851587, -1.13520398, 0.27886807, -0.18628806, 0.09678418, 0.37409196, 1.00002368):
        poly = c + t * poly
    tail = 0.5 * t * torch.exp(-z * z - 1.26551223 + t * poly)
    return torch.where(x < 0, tail, 1.0 - tail)


def angles(px, py, pz):
    """pT (clamped away from 0), eta = asinh(pz / pT) and the unit transverse direction
    [..., 2] (cos phi, sin phi): no atan2 in the exported graph; the clamps keep zero-padded
    slots finite."""
    pt = torch.sqrt(px**2 + py**2).clamp(min=1e-6)
    p = torch.sqrt(px**2 + py**2 + pz**2)
    eta = torch.log((p + pz).clamp(min=1e-6) / pt)
    return pt, eta, torch.stack([px / pt, py / pt], dim=-1)


class MassParT(nn.Module):
    """ParT backbone, event head, particle head and mass readout (see the module docs).

    `forward` returns the log of the 138 probabilities and the particle logits (training);
    `ExportedMassParT` wraps it for ONNX (probabilities only). `fused_pairs`: the pair
    embedding's training passes on a CPU in training/pair_embed.c (False: weaver's code)."""

    def __init__(self, n_features=19, min_sigma_gev=2.0, for_inference=False, fused_pairs=True, log_space_cells=False):
        super().__init__()
        self.log_space_cells = log_space_cells
        no_dropout = {"dropout": 0.0, "attn_dropout": 0.0, "activation_dropout": 0.0}
        self.part = ParticleTransformer(
            input_dim=n_features,
            num_classes=3,
            pair_input_dim=4,
            trim=False,
            for_inference=for_inference,
            block_params=no_dropout,
            **TOY,
        )
        if not for_inference:
            channels_last_pair_mlp(self.part.pair_embed)  # eval mode and GPUs
            if fused_pairs:
                use_fused_pair_embed(self.part.pair_embed)  # training on a CPU
        use_stable_pair_features(self.part.pair_embed)  # inference, validation and the export
        embed = TOY["embed_dims"][-1]
        self.head_norm = nn.LayerNorm(embed)
        self.boson_head = nn.Linear(embed, 1)
        self.pair_head = nn.Linear(embed, PAIR_HEAD_DIM)
        self.pair_bias = nn.Parameter(torch.tensor(2.0))
        # one logit per pairing from its two pairs' (m_lo, m_hi, pT_lo, pT_hi) / 100 GeV and the
        # Delta R^2 between the two clusters of each pair
        self.pairing_head = nn.Sequential(nn.Linear(6, 32), nn.GELU(), nn.Linear(32, 1))
        # the mass resolution, GeV: min_sigma + softplus(raw); starts at about 10 GeV
        self.min_sigma = min_sigma_gev
        self.raw_sigma = nn.Parameter(torch.tensor(math.log(math.expm1(8.0))))
        # the clusters' angular width: 0.05 + softplus(raw); starts at 0.2
        self.raw_tau = nn.Parameter(torch.tensor(math.log(math.expm1(0.15))))
        self.register_buffer("edges", torch.tensor(CELL_EDGES))
        self.register_buffer("pairs", pair_matrix())

    @torch.jit.ignore
    def no_weight_decay(self):
        return {"part.cls_token", "raw_sigma", "raw_tau"}

    def tau(self):
        """The clusters' angular width (Delta R)."""
        return 0.05 + nn.functional.softplus(self.raw_tau)

    def sigma(self):
        return self.min_sigma + nn.functional.softplus(self.raw_sigma)

    def exact_dtype(self, x):
        """float64 outside training, where every runtime must compute the same numbers (the
        readout's differences of nearly equal numbers, see `clusters`); in training the type of
        `x`: float32 rounding is noise to a gradient, and float64 cost 10 % of a step."""
        return x.dtype if self.training else torch.float64

    def cell_probabilities(self, mass):
        """[N] masses -> [N, 16]: a Gaussian of width `sigma` integrated over each cell, as
        Phi(b) - Phi(a) = Phi(-a) - Phi(-b) from the lower tail where the cell lies above the
        mass, so that a cell far from the mass is a difference of two small tails, not of two
        numbers near 1 (as in log_cell_probabilities)."""
        z = (self.edges[None, :] - mass[:, None]) / self.sigma()
        a, b = z[:, :-1], z[:, 1:]
        upper = a > 0
        lo, hi = torch.where(upper, -b, a), torch.where(upper, -a, b)
        # in float64 (outside training): in float32 the exponent's rounding alone costs 5e-6
        # of Phi at -6
        wide = self.exact_dtype(mass)
        return (normal_cdf(hi.to(wide)) - normal_cdf(lo.to(wide))).to(mass.dtype)

    def heads(self, x):
        """Particle embeddings [N, P, E] -> boson logits [N, P] and, in training, same-quark
        logits [N, P, P] (None in inference: the readout does not use them)."""
        x = self.head_norm(x)
        if not self.training:
            return self.boson_head(x)[..., 0], None
        e = self.pair_head(x)
        # a distance, not a dot product: every particle is closest to itself, and no particle
        # of a large embedding attracts all the others
        sq = (e * e).sum(-1)
        d2 = (sq[:, :, None] + sq[:, None, :] - 2.0 * torch.bmm(e, e.transpose(1, 2))).clamp(min=0.0)
        pair = self.pair_bias - d2 / math.sqrt(PAIR_HEAD_DIM)
        return self.boson_head(x)[..., 0], pair

    def clusters(self, boson_logits, vectors, mask):
        """The four clusters' four-vectors [N, 4, 4] ((px, py, pz, E) per cluster, in
        `exact_dtype`) and each particle's weights in them [N, P, 4].

        Outside training the distances and the clusters' sums are taken in float64 and only
        then rounded: eta = ln((p + pz) / pT) of a backward particle and 1 - cos(Delta phi) of
        a near one are differences of nearly equal numbers, and the pairings take E^2 - |p|^2
        of the clusters' sums, which for a pair of a few GeV made of particles of hundreds is a
        difference of nearly equal squares. In float32 each depended on the order of the
        arithmetic, which differs between runtimes: torch and onnxruntime differed by up to
        1.8e-4 on such events (models/README.md "Inputs without cancellation")."""
        dtype = vectors.dtype
        boson = torch.sigmoid(boson_logits) * mask[:, 0]  # [N, P]
        wide = self.exact_dtype(vectors)
        pt, eta, direction = angles(*(vectors[:, k].to(wide) for k in range(3)))
        cos_dphi = torch.bmm(direction, direction.transpose(1, 2))
        # clamped: a particle's distance to itself is rounding noise of either sign
        dr2 = ((eta[:, :, None] - eta[:, None, :]) ** 2 + 2.0 * (1.0 - cos_dphi)).clamp(min=0.0).to(dtype)  # [N, P, P]
        score = boson * pt.to(dtype)
        slots = torch.arange(score.shape[1], device=score.device)
        anchor_logits = []
        for _ in range(N_CLUSTERS):
            # the anchor as a one-hot row (no gather in the exported graph); ties (an event
            # with fewer than four particles once its anchors score exactly 0) go to the first
            # slot, so every runtime and every padding picks the same one
            first = score.argmax(dim=1, keepdim=True)
            anchor = (slots[None, :] == first).to(score.dtype).detach()
            d2 = torch.bmm(anchor[:, None, :], dr2)[:, 0]
            anchor_logits.append(-d2 / self.tau() ** 2)
            # a chosen anchor scores exactly 0, not 1 - exp(-noise)
            score = score * (1.0 - anchor) * (1.0 - torch.exp(-d2 / (2.0 * ANCHOR_RADIUS**2)))
        w = torch.softmax(torch.stack(anchor_logits, dim=2), dim=2) * (boson**2)[:, :, None]  # [N, P, 4]
        return torch.bmm(vectors.to(wide), w.to(wide)).transpose(1, 2), w

    def pairings(self, clusters):
        """Per pairing, the two pair masses [N, 3, 2] and the pairings' log weights [N, 3]."""
        masses, pts, drs = [], [], []
        pt_c, eta_c, dir_c = angles(clusters[..., 0], clusters[..., 1], clusters[..., 2])  # [N, 4]
        for pair in PAIRINGS:
            p = torch.stack([clusters[:, i] + clusters[:, j] for i, j in pair], dim=1)  # [N, 2, 4]
            m2 = p[..., 3] ** 2 - p[..., 0] ** 2 - p[..., 1] ** 2 - p[..., 2] ** 2
            masses.append(torch.sqrt(m2.clamp(min=1.0)))
            pts.append(torch.sqrt(p[..., 0] ** 2 + p[..., 1] ** 2))
            drs.append(torch.stack([
                (eta_c[:, i] - eta_c[:, j]) ** 2 + 2.0 * (1.0 - (dir_c[:, i] * dir_c[:, j]).sum(-1)) for i, j in pair
            ], dim=1))
        dtype = self.raw_sigma.dtype
        m, pt, dr2 = (torch.stack(v, dim=1).to(dtype) for v in (masses, pts, drs))  # [N, 3, 2]
        first_lo = m[..., 0] <= m[..., 1]
        lo, hi = torch.minimum(m[..., 0], m[..., 1]), torch.maximum(m[..., 0], m[..., 1])
        ordered = [torch.where(first_lo, v[..., 0], v[..., 1]) for v in (pt, dr2)] + [
            torch.where(first_lo, v[..., 1], v[..., 0]) for v in (pt, dr2)]
        x = torch.stack([lo / 100.0, hi / 100.0, ordered[0] / 100.0, ordered[2] / 100.0, ordered[1], ordered[3]], dim=2)
        return m, torch.log_softmax(self.pairing_head(x)[..., 0], dim=1)

    def log_cell_probabilities(self, mass):
        """[N] masses -> [N, 16]: the log of cell_probabilities, exact far from the mass too (in
        float, a Gaussian's integral over a cell 10 sigma away is 0)."""
        z = (self.edges[None, :] - mass[:, None]) / self.sigma()
        a, b = z[:, :-1], z[:, 1:]
        # Phi(b) - Phi(a) = Phi(-a) - Phi(-b): take the lower tail, where log_ndtr is exact
        upper = a > 0
        lo, hi = torch.where(upper, -b, a), torch.where(upper, -a, b)
        log_lo, log_hi = torch.special.log_ndtr(lo), torch.special.log_ndtr(hi)
        return log_hi + torch.log1p(-torch.exp((log_lo - log_hi).clamp(max=-1e-7)))

    def log_mass_cells(self, masses, log_weights):
        """mass_cells in log space, for training: where the readout's masses are far from every
        cell (a new model's clusters weigh their particles by b^2 and start light), the cells'
        probabilities vanish under mass_cells' floor of 1e-7 and with them the gradient that
        would move the masses; here it stays."""
        n = masses.shape[0]
        lp = self.log_cell_probabilities(masses.reshape(-1)).reshape(n, 3, 2, N_CELLS)
        outer = (lp[:, :, 0, :, None] + lp[:, :, 1, None, :]).flatten(2)  # [N, 3, 256]
        ordered = torch.logsumexp(log_weights[:, :, None] + outer, dim=1)  # [N, 256]
        cells = torch.logsumexp(ordered[:, :, None] + torch.log(self.pairs)[None], dim=1)  # [N, 136]
        return cells - torch.logsumexp(cells, dim=1, keepdim=True)

    def mass_cells(self, masses, log_weights):
        """[N, 3, 2] pair masses and [N, 3] pairing log weights -> log p of the 136 classes."""
        if self.training and self.log_space_cells:
            return self.log_mass_cells(masses, log_weights)
        n = masses.shape[0]
        p = self.cell_probabilities(masses.reshape(-1)).reshape(n, 3, 2, N_CELLS)
        outer = (p[:, :, 0, :, None] * p[:, :, 1, None, :]).flatten(2)  # [N, 3, 256]
        cells = torch.bmm(log_weights.exp()[:, None, :], outer)[:, 0] @ self.pairs + 1e-7
        return torch.log(cells) - torch.log(cells.sum(dim=1, keepdim=True))

    def forward(self, features, vectors, mask):
        x, padding_mask = self.part._forward_encoder(features, v=vectors, mask=mask)
        event_logits = self.part.fc(self.part._forward_aggregator(x, padding_mask))
        boson_logits, pair_logits = self.heads(x)
        clusters, cluster_weights = self.clusters(boson_logits, vectors, mask)
        masses, log_weights = self.pairings(clusters)
        log_cells = self.mass_cells(masses, log_weights)
        log_event = torch.log_softmax(event_logits, dim=1)
        log_probs = torch.cat([log_event[:, :1] + log_cells, log_event[:, 1:]], dim=1)
        return log_probs, (boson_logits, pair_logits), (masses, log_weights, cluster_weights)


class ExportedMassParT(nn.Module):
    """The contract of the exported file: (pf_features, pf_vectors, pf_mask) -> softmax [N, 138]."""

    def __init__(self, model):
        super().__init__()
        self.model = model

    def forward(self, features, vectors, mask):
        return torch.exp(self.model(features, vectors, mask)[0])


def particle_loss(heads, truth, vectors, mask):
    """Per event: the binary cross entropy of the boson head (from a boson's quark or not) over
    the real particles plus that of the parton head (same quark or not) over the pairs of real
    particles that both come from a boson's quark (in training), each particle weighted by its energy and each
    pair by the product of theirs: the masses are made of the energetic particles, and the
    toy's soft ones spread over wide angles, where nothing tells their quark (a cut at
    Delta R < 0.4 names 80 % of the pairs right, calling them all "different" 73 %).
    `truth`: 0 neither, k > 0 the quark k - 1."""
    boson_logits, pair_logits = heads
    bce = nn.functional.binary_cross_entropy_with_logits
    energy = vectors[:, 3] * mask[:, 0]
    from_boson = (truth > 0).to(energy.dtype)
    boson = (bce(boson_logits, from_boson, reduction="none") * energy).sum(1) / energy.sum(1).clamp(min=1e-6)
    if pair_logits is None:  # an inference-mode model has no parton head
        return boson
    e_boson = energy * from_boson
    pairs = e_boson[:, :, None] * e_boson[:, None, :]
    same = (truth[:, :, None] == truth[:, None, :]).to(energy.dtype)
    pair = (bce(pair_logits, same, reduction="none") * pairs).sum((1, 2)) / pairs.sum((1, 2)).clamp(min=1e-6)
    return boson + pair


def pairing_loss(log_weights, cluster_weights, boson, vectors):
    """Per event: the cross entropy of the pairing weights against the true pairing, where the
    clusters name it (each cluster is the boson that most of its energy comes from, two
    clusters per boson); 0 elsewhere. `boson`: 1 or 2 per particle, 0 neither."""
    energy = vectors[:, 3][:, :, None] * cluster_weights  # [N, P, 4]
    share = torch.stack([(energy * (boson == b)[:, :, None]).sum(1) for b in (1, 2)], dim=2)  # [N, 4, 2]
    label = share.argmax(2)  # [N, 4]: 0 or 1
    named = (label.sum(1) == 2) & (share.sum(2) > 0).all(1)
    truth = torch.stack([(label[:, i] == label[:, j]) & (label[:, k] == label[:, l]) for (i, j), (k, l) in PAIRINGS], dim=1)
    target = truth.float().argmax(1)
    ce = -log_weights.gather(1, target[:, None])[:, 0]
    return torch.where(named & truth.any(1), ce, torch.zeros_like(ce))
