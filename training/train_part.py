#!/usr/bin/env python3
"""Trains one toy event-level ParT with a mass readout (training/part_mass_net.py) in a loop of
its own, resuming from its checkpoint, and exports it to ONNX.

    training/train_part.sh SEED --minutes M     (the usual entry point; models/README.md)

Stages (`--stages`, default train,export):
- train: continues from models/part_toy_seedSEED.ckpt.pt when it exists (weights, their moving
  average, optimizer state, step, events seen, the random state), else starts from SEED; stops
  after --minutes and writes the checkpoint back, also every --checkpoint-minutes. Every
  --validate-minutes it measures the held-out tenth of the training events and appends a line
  to models/part_toy_seedSEED.log.jsonl (events seen, losses, the validation metrics, the
  data files, commit and versions).
- export: the moving average of the weights, `ExportedMassParT` around an inference-mode
  model, opset 14, the legacy exporter, inputs pf_features / pf_vectors / pf_mask (dynamic N,
  n_pf), output softmax [N, 138]; checks torch against onnxruntime (at most 1e-5 apart) at
  n_pf 128 and 40 on the first 400 events of every test file in --data.

The data are the .npz files of training/part_tensors.py (from training/make_part_data.sh):
train_*.npz in --data. The learning rate warms up over the first 200 steps and then stays
flat: an exported model is the exponential moving average of the weights (decay
--ema-decay), which does what a decaying rate would without fixing the length of the run in
advance, so that every later run can add to the same model.
"""

import argparse
import gc
import glob
import hashlib
import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
sys.path.insert(0, str(HERE))


# glibc returns freed blocks above 128 kB (up to 32 MB as it adapts) to the system, and a
# training step frees and reallocates tens of MB of tensors: on the VMs a fresh page costs
# microseconds, which was about a tenth of a step. These keep freed memory in the process.
MALLOC_TUNABLES = "glibc.malloc.mmap_threshold=33554432:glibc.malloc.trim_threshold=4294967296"


def keep_freed_memory():
    """Restarts this interpreter with MALLOC_TUNABLES unless it already runs with them (glibc
    reads them at start only). Call it first, before torch is imported."""
    if sys.platform == "linux" and MALLOC_TUNABLES not in os.environ.get("GLIBC_TUNABLES", ""):
        tunables = ":".join(t for t in (os.environ.get("GLIBC_TUNABLES"), MALLOC_TUNABLES) if t)
        os.execve(sys.executable, [sys.executable, *sys.argv], {**os.environ, "GLIBC_TUNABLES": tunables})


def set_threads(n):
    for k in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
        os.environ.setdefault(k, str(n))
    import torch

    torch.set_num_threads(n)
    try:
        torch.set_num_interop_threads(1)
    except RuntimeError:
        pass


class TrainingData:
    """The train_*.npz events of a folder as tensors in memory, split 90 / 10 into training and
    validation by a fixed permutation (seed 0, so every run and seed holds out the same
    events), with per-event loss weights: each of signal (every mass class), QCD and other has
    the same total weight, and within the signal every mass cell the same (at most
    `max_cell_weight` times an event's), so that the mass readout learns a flat prior over the
    cells (the toy's 4j selection keeps heavy pairs far more often)."""

    KEYS = ("pf_features", "pf_vectors", "pf_mask", "truth_label", "particle_truth", "particle_boson",
            "gen_higgs1_mass", "gen_higgs2_mass")

    def __init__(self, folder, max_cell_weight=20.0):
        import numpy as np
        import torch

        from part_mass_net import N_MASS

        self.files = sorted(glob.glob(f"{folder}/train_*.npz"))
        if not self.files:
            sys.exit(f"no train_*.npz in {folder}: run training/make_part_data.sh and training/part_tensors.py")
        parts = {k: [] for k in self.KEYS}
        for f in self.files:
            with np.load(f) as z:
                for k in self.KEYS:
                    parts[k].append(z[k])
        a = {k: torch.from_numpy(np.concatenate(v)) for k, v in parts.items()}
        # Which events these are (regenerated files keep their names; fresh seeds change this).
        digest = hashlib.sha1()
        for k in ("truth_label", "gen_higgs1_mass", "gen_higgs2_mass"):
            digest.update(a[k].numpy().tobytes())
        self.fingerprint = digest.hexdigest()[:12]
        a["particle_truth"] = a["particle_truth"].long()
        a["particle_boson"] = a["particle_boson"].long()
        n = len(a["truth_label"])
        perm = torch.randperm(n, generator=torch.Generator().manual_seed(0))
        n_val = n // 10
        self.val = {k: v[perm[:n_val]] for k, v in a.items()}
        self.train = {k: v[perm[n_val:]] for k, v in a.items()}
        label = self.train["truth_label"]
        counts = torch.bincount(label, minlength=N_MASS + 2).double()
        cell = (counts[:N_MASS].sum() / (N_MASS * counts[:N_MASS].clamp(min=1))).clamp(max=max_cell_weight)
        groups = torch.where(label < N_MASS, 0, label - N_MASS + 1)
        w = torch.where(label < N_MASS, cell[label.clamp(max=N_MASS - 1)], torch.ones_like(label, dtype=torch.float64))
        for g in range(3):
            w[groups == g] *= len(label) / (3 * w[groups == g].sum())
        self.weights = w.float()
        self.n_train = len(label)

    def to(self, device):
        """Every array on `device` (a GPU holds the whole set; batches are then slices of it)."""
        self.val = {k: v.to(device) for k, v in self.val.items()}
        self.train = {k: v.to(device) for k, v in self.train.items()}
        self.weights = self.weights.to(device)
        return self

    def batch(self, idx):
        idx = idx.to(self.weights.device)
        return {k: v[idx] for k, v in self.train.items()}, self.weights[idx]


def losses(model, batch, particle_weight):
    """Per event: the 138-class negative log likelihood and (signal only) the particle and
    pairing losses."""
    import torch

    from part_mass_net import N_MASS, pairing_loss, particle_loss

    log_probs, heads, readout = model(batch["pf_features"], batch["pf_vectors"], batch["pf_mask"])
    label = batch["truth_label"]
    nll = -log_probs.gather(1, label[:, None])[:, 0]
    signal = (label < N_MASS).float()
    part = particle_loss(heads, batch["particle_truth"], batch["pf_vectors"], batch["pf_mask"])
    part = part + pairing_loss(readout[1], readout[2], batch["particle_boson"], batch["pf_vectors"])
    return nll, particle_weight * part * signal, log_probs, heads, readout


def optimizer(model, lr):
    """AdamW, weight decay 0.01 on the weight matrices only; one fused kernel for all parameters
    (the per-parameter loop was a few ms of every step on a CPU)."""
    import torch

    decay, no_decay = [], []
    for name, p in model.named_parameters():
        (no_decay if name in model.no_weight_decay() or p.ndim < 2 else decay).append(p)
    groups = [{"params": decay, "weight_decay": 0.01}, {"params": no_decay, "weight_decay": 0.0}]
    return torch.optim.AdamW(groups, lr=lr, fused=True)


def load_optimizer(opt, saved):
    """The saved optimizer state, run by the fused kernel whatever the checkpoint's run used."""
    opt.load_state_dict(saved)
    for group in opt.param_groups:
        group["fused"], group["foreach"] = True, None


class TrainingStep:
    """One step of train(): the losses, AdamW with the gradient norm clipped at 5, then the
    moving average of the weights (its decay grows to `ema_decay` over the first steps, so that
    the weights it starts from are soon forgotten). training/bench_part_training.py times this,
    so that the benchmark runs what the training runs."""

    def __init__(self, model, ema, opt, particle_weight, ema_decay):
        self.model, self.opt = model, opt
        self.particle_weight, self.ema_decay = particle_weight, ema_decay
        pairs = list(zip(ema.state_dict().values(), model.state_dict().values()))
        self.ema_floats = [e for e, _ in pairs if e.dtype.is_floating_point]
        self.model_floats = [m for e, m in pairs if e.dtype.is_floating_point]
        self.ema_others = [(e, m) for e, m in pairs if not e.dtype.is_floating_point]

    def __call__(self, batch, weights, lr, step):
        """Returns the batch's per-event losses (nll, particle)."""
        import torch

        nll, part, *_ = losses(self.model, batch, self.particle_weight)
        loss = (weights * (nll + part)).mean()
        for group in self.opt.param_groups:
            group["lr"] = lr
        self.opt.zero_grad(set_to_none=True)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(self.model.parameters(), 5.0)
        self.opt.step()
        decay = min(self.ema_decay, (1 + step) / (10 + step))
        with torch.no_grad():
            torch._foreach_mul_(self.ema_floats, decay)
            torch._foreach_add_(self.ema_floats, self.model_floats, alpha=1 - decay)
            for e, m in self.ema_others:
                e.copy_(m)
        return nll, part


def validate(model, data, max_events=4000):
    """Held-out metrics: losses (the boson head's alone: the model is in inference mode), AUC of
    D (signal vs QCD, vs other), the energy-weighted accuracy of the boson head and the mass
    resolution of the most probable pairing on signal events."""
    import numpy as np
    import torch

    from part_mass_net import N_MASS

    model.eval()
    v = {k: t[:max_events] for k, t in data.val.items()}
    out = {"nll": [], "particle": [], "d": [], "boson_ok": [], "real": [], "m": []}
    with torch.no_grad():
        for i in range(0, len(v["truth_label"]), 256):
            b = {k: t[i:i + 256] for k, t in v.items()}
            nll, part, log_probs, (boson, _), (masses, log_weights, _) = losses(model, b, 1.0)
            out["nll"].append(nll)
            out["particle"].append(part)
            out["d"].append(log_probs[:, :N_MASS].exp().sum(1))
            # energy-weighted, as the particle loss
            t = b["particle_truth"]
            energy = b["pf_vectors"][:, 3] * b["pf_mask"][:, 0]
            out["boson_ok"].append((((boson > 0) == (t > 0)).float() * energy).sum(1))
            out["real"].append(energy.sum(1))
            # the masses of the most probable pairing
            best = log_weights.argmax(1)
            out["m"].append(masses[torch.arange(len(best), device=best.device), best])
    model.train()
    cat = {k: torch.cat(x).cpu().numpy() for k, x in out.items()}
    v = {k: t.cpu() for k, t in v.items()}
    label = v["truth_label"].numpy()
    sig, qcd, other = label < N_MASS, label == N_MASS, label == N_MASS + 1
    gen = np.stack([v["gen_higgs1_mass"].numpy(), v["gen_higgs2_mass"].numpy()], 1)[sig]
    m = np.sort(cat["m"][sig], 1)
    dm = (m - np.sort(gen, 1)).ravel()
    q16, q50, q84 = np.percentile(dm, [16, 50, 84])
    return {
        "val_events": int(len(label)),
        "val_nll": float(cat["nll"].mean()),
        "val_particle_loss_signal": float(cat["particle"][sig].mean()),
        "val_boson_accuracy_signal": float(cat["boson_ok"][sig].sum() / cat["real"][sig].sum()),
        "tau": float(model.tau()),
        "val_mass_median_shift_gev": float(q50),
        "val_mass_half68_gev": float((q84 - q16) / 2),
        "val_auc_d_signal_vs_qcd": auc(cat["d"][sig], cat["d"][qcd]),
        "val_auc_d_signal_vs_other": auc(cat["d"][sig], cat["d"][other]),
        "sigma_gev": float(model.sigma()),
    }


def auc(pos, neg):
    import numpy as np

    s = np.concatenate([pos, neg])
    order = np.argsort(s, kind="stable")
    ranks = np.empty(len(s))
    ranks[order] = np.arange(1, len(s) + 1)
    _, inv, cnt = np.unique(s, return_inverse=True, return_counts=True)
    ranks = np.bincount(inv, ranks)[inv] / cnt[inv]
    return float((ranks[: len(pos)].sum() - len(pos) * (len(pos) + 1) / 2) / (len(pos) * len(neg)))


def device_name(device):
    """The device a run trained on, as its log records it."""
    import torch

    return torch.cuda.get_device_name(device) if device.type == "cuda" else "cpu"


def default_device():
    import torch

    return "cuda" if torch.cuda.is_available() else "cpu"


def provenance():
    import numpy
    import torch

    commit = subprocess.run(["git", "-C", str(REPO), "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
    return {"commit": commit, "torch": torch.__version__, "numpy": numpy.__version__}


class Checkpoint:
    """models/NAME.ckpt.pt (NAME: part_toy_seedSEED unless --name says otherwise): everything a
    later run needs to go on; models/NAME.log.jsonl its validation log."""

    def __init__(self, args):
        name = args.name or f"part_toy_seed{args.seed}"
        self.path = REPO / "models" / f"{name}.ckpt.pt"
        self.log = REPO / "models" / f"{name}.log.jsonl"
        self.onnx = REPO / "models" / f"{name}.onnx"
        self.path.parent.mkdir(parents=True, exist_ok=True)

    def load(self):
        import torch

        return torch.load(self.path, map_location="cpu", weights_only=False) if self.path.exists() else None

    def save(self, state):
        import torch

        partial = self.path.with_suffix(".partial")
        torch.save(state, partial)
        partial.rename(self.path)

    def append_log(self, line):
        with open(self.log, "a") as f:
            f.write(json.dumps(line) + "\n")


def train(args):
    import torch

    from part_mass_net import MassParT

    ckpt = Checkpoint(args)
    state = ckpt.load()
    torch.manual_seed(args.seed)
    device = torch.device(args.device)
    if device.type == "cuda":
        # TF32 products: the float32 model's numbers, at tensor-core speed
        torch.backends.cuda.matmul.allow_tf32 = True
        torch.backends.cudnn.allow_tf32 = True
    model = MassParT(log_space_cells=args.log_space_cells).to(device)
    ema = MassParT().to(device)
    opt = optimizer(model, args.lr)
    step, events = 0, 0
    if state:
        model.load_state_dict(state["model"])
        ema.load_state_dict(state["ema"])
        load_optimizer(opt, state["optimizer"])
        step, events = state["step"], state["events_seen"]
        torch.set_rng_state(state["rng"])
        print(f"resumed {ckpt.path.name}: step {step}, {events} events seen")
    else:
        if args.init_from:
            # a new head on a trained backbone: take every weight whose name and shape match
            init = torch.load(args.init_from, map_location="cpu", weights_only=False)
            own = model.state_dict()
            taken = {k: v for k, v in init["ema"].items() if k in own and own[k].shape == v.shape}
            model.load_state_dict(taken, strict=False)
            events = init["events_seen"]
            print(f"initialised {len(taken)} of {len(own)} tensors from {args.init_from} ({events} events seen)")
        ema.load_state_dict(model.state_dict())
    for p in ema.parameters():
        p.requires_grad_(False)
    data = TrainingData(args.data, args.max_cell_weight).to(device)
    print(f"{data.n_train} training events from {len(data.files)} files")

    def save():
        ckpt.save({"model": model.state_dict(), "ema": ema.state_dict(), "optimizer": opt.state_dict(),
                   "step": step, "events_seen": events, "rng": torch.get_rng_state(),
                   "seed": args.seed, "args": vars(args)})

    run = {"run_started": time.strftime("%Y-%m-%dT%H:%M:%S"), "seed": args.seed, "data": [Path(f).name for f in data.files],
           "data_events": data.n_train + len(data.val["truth_label"]), "data_fingerprint": data.fingerprint,
           "init_from": args.init_from and Path(args.init_from).name, "particle_weight": args.particle_weight,
           "log_space_cells": args.log_space_cells,
           "threads": args.threads, "device": device_name(device),
           "pair_embed": "pair_embed.c" if device.type == "cpu" else "weaver", **provenance()}
    train_step = TrainingStep(model, ema, opt, args.particle_weight, args.ema_decay)
    # the model and the data are here to stay: the collector need not walk them again
    gc.freeze()
    t_start = last_ckpt = last_val = time.time()
    t_steps, n_steps = 0.0, 0
    running = {"nll": 0.0, "particle": 0.0, "n": 0}
    model.train()
    while time.time() - t_start < 60 * args.minutes:
        t0 = time.time()
        idx = torch.randint(data.n_train, (args.batch_size,))
        batch, w = data.batch(idx)
        nll, part = train_step(batch, w, args.lr * min(1.0, (step + 1) / 200), step)
        step += 1
        events += args.batch_size
        t_steps += time.time() - t0
        n_steps += 1
        running["nll"] += nll.detach().mean().item()
        running["particle"] += part.detach().sum().item() / max(1, int((batch["truth_label"] < 136).sum()))
        running["n"] += 1
        if time.time() - last_val > 60 * args.validate_minutes:
            line = {**run, "step": step, "events_seen": events, "train_events_per_s": n_steps * args.batch_size / t_steps,
                    "train_nll": running["nll"] / running["n"], "train_particle_loss_signal": running["particle"] / running["n"],
                    **validate(ema, data)}
            ckpt.append_log(line)
            print(json.dumps(line), flush=True)
            running = {"nll": 0.0, "particle": 0.0, "n": 0}
            last_val = time.time()
        if time.time() - last_ckpt > 60 * args.checkpoint_minutes:
            save()
            last_ckpt = time.time()
    save()
    print(f"saved {ckpt.path}: step {step}, {events} events seen")


# Events of each test file that the export is checked on, and per model call.
EXPORT_CHECK_EVENTS = 400
EXPORT_CHECK_BATCH = 100


def export(args):
    import numpy as np
    import onnxruntime as ort
    import torch

    from export_part import export_onnx
    from part_mass_net import ExportedMassParT, MassParT

    ckpt = Checkpoint(args)
    state = ckpt.load()
    if state is None:
        sys.exit(f"no checkpoint for seed {args.seed}: train first")
    model = ExportedMassParT(MassParT(for_inference=True))
    model.model.load_state_dict(state["ema"])
    model.eval()
    out = ckpt.onnx
    torch.manual_seed(0)
    export_onnx(model, out, 19)
    sess = ort.InferenceSession(str(out), providers=["CPUExecutionProvider"])
    # The first EXPORT_CHECK_EVENTS events of every test file in the data (each file once,
    # however many links name it), at two lengths, in batches: the hardest events are rare
    # (one in a few hundred came near the limit before the readout's inputs were computed
    # without cancellation, models/README.md "Inputs without cancellation").
    tests = sorted({Path(p).resolve() for p in glob.glob(f"{args.data}/test*.npz")})
    if not tests:
        sys.exit(f"no test*.npz in {args.data} to check the export on")
    worst = 0.0
    for test in tests:
        with np.load(test) as z:
            feed = {k: z[k][:EXPORT_CHECK_EVENTS] for k in ("pf_features", "pf_vectors", "pf_mask")}
        for n_pf in (128, 40):
            diff = 0.0
            for start in range(0, len(feed["pf_mask"]), EXPORT_CHECK_BATCH):
                f = {k: np.ascontiguousarray(v[start:start + EXPORT_CHECK_BATCH, :, :n_pf]) for k, v in feed.items()}
                with torch.no_grad():
                    ref = model(*[torch.from_numpy(f[k]) for k in ("pf_features", "pf_vectors", "pf_mask")]).numpy()
                diff = max(diff, float(np.abs(ref - sess.run(["softmax"], f)[0]).max()))
            print(f"{test}: {len(feed['pf_mask'])} events, {n_pf} particles: torch vs onnxruntime max abs {diff:.2e}")
            worst = max(worst, diff)
    print(f"wrote {out}: {out.stat().st_size} bytes, {state['events_seen']} events seen; torch vs onnxruntime max abs {worst:.2e}")
    if worst > 1e-5:
        sys.exit("torch and onnxruntime disagree by more than 1e-5")


def main():
    keep_freed_memory()
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seed", type=int, required=True)
    ap.add_argument("--name", help="the checkpoint and log under models/ (default part_toy_seedSEED; e.g. "
                    "ablation/event_label_only for runs that must not touch the committed models)")
    ap.add_argument("--data", default="/tmp/hh4b-train/part3")
    ap.add_argument("--minutes", type=float, default=30.0)
    ap.add_argument("--batch-size", type=int, default=128)
    ap.add_argument("--lr", type=float, default=2e-3)
    ap.add_argument("--ema-decay", type=float, default=0.999)
    ap.add_argument("--particle-weight", type=float, default=1.0, help="weight of the particle loss (0: the event label alone)")
    ap.add_argument("--max-cell-weight", type=float, default=20.0)
    ap.add_argument("--log-space-cells", action="store_true",
                    help="the mass likelihood in log space in training (part_mass_net.MassParT.log_mass_cells)")
    ap.add_argument("--validate-minutes", type=float, default=10.0)
    ap.add_argument("--checkpoint-minutes", type=float, default=10.0)
    ap.add_argument("--threads", type=int, default=1, help="CPU threads of torch")
    ap.add_argument("--device", help="cpu or cuda (default: cuda when torch sees a GPU)")
    ap.add_argument("--init-from", help="start a new checkpoint from the matching weights of this one (a changed head)")
    ap.add_argument("--stages", default="train,export")
    args = ap.parse_args()
    set_threads(args.threads)
    args.device = args.device or default_device()
    stages = args.stages.split(",")
    if "train" in stages:
        train(args)
    if "export" in stages:
        export(args)


if __name__ == "__main__":
    main()
