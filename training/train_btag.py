#!/usr/bin/env python3
"""Trains a toy AK4 b-tagger with SophonAK4's input/output contract and exports it to ONNX.

    .venv/bin/python training/train_btag.py --out models/btag_toy.onnx
    (HH4B=path/to/hh4b; one thread; data in /tmp/hh4b-train/btag; see models/README.md)

Data: toy hh4b, ttbar and qcd events from `hh4b generate`; AK4 jets clustered with the Python
fastjet package (anti-kt R = 0.4, E-scheme, every particle with pT > 0 and |eta| <= 5) with
the event's B and D hadrons added as ghosts (momenta scaled by 1e-18); jets with pT > 30 GeV and
|eta| < 2.5. Label: b if a ghost B hadron is among the constituents, else c if a ghost D hadron
is, else light. Features: SophonAK4's 17 per-constituent features, 4-vectors and mask from
modules/scripts/sophon_reference.py (pT-sorted, at most 128 constituents), imported, not copied.

Model: weaver-core's ParticleTransformer (17 inputs, embed (32, 64, 32), pair embed
(16, 16, 16), 4 heads, 2 + 1 blocks, fc 64) with 32 softmax outputs, trained on classes 0 (b),
5 (c) and 10 (light), so that SophonAK4's sums B = sum p[0..=4], C = sum p[5..=9],
L = sum p[10..=17] + sum p[24..=27] + p[31] are this model's b, c and light probabilities.
Export: padded slots (mask 0) get the 4-vector (1, 0, 0, 1) first (see PaddingSafe), then
opset 14, legacy exporter, inputs pf_features [N, 17, n_pf], pf_vectors [N, 4, n_pf],
pf_mask [N, 1, n_pf], output softmax [N, 32], N and n_pf dynamic (as sophonak4.onnx).
"""

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import numpy as np
import torch

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
sys.path.insert(0, str(REPO / "modules" / "scripts"))
import sophon_reference as sr  # noqa: E402  (the SophonAK4 feature code)

CLASS_OF = {"b": 0, "c": 5, "l": 10}
SAMPLES = [("hh4b", 3000, 301), ("ttbar", 3000, 302), ("qcd", 3000, 303)]
TEST_SAMPLES = [("hh4b", 400, 401), ("ttbar", 400, 402), ("qcd", 400, 403)]
TINY = dict(embed_dims=[32, 64, 32], pair_embed_dims=[16, 16, 16], num_heads=4,
            num_layers=2, num_cls_layers=1, fc_params=[(64, 0.1)])


def generate(hh4b, work, process, n, seed):
    path = work / f"{process}_{seed}.parquet"
    if not path.exists():
        subprocess.run(["nice", "-n", "19", hh4b, "generate", "--process", process, "-n", str(n),
                        "--seed", str(seed), "-o", str(path)], check=True)
    return path


def jets_of(path, max_events=None):
    """(features [17, n], vectors [4, n], label) of every selected jet of the file."""
    import fastjet
    import pyarrow.parquet as pq

    cols = sr.RAW_COLUMNS + [f"gen_{h}hadron_{c}" for h in "bc" for c in ("px", "py", "pz", "energy")]
    t = pq.read_table(path, columns=cols).to_pydict()
    jdef = fastjet.JetDefinition(fastjet.antikt_algorithm, 0.4)
    out = []
    n_ev = len(t["part_px"]) if max_events is None else min(max_events, len(t["part_px"]))
    for ev in range(n_ev):
        parts = {c: np.asarray(t[c][ev]) for c in sr.RAW_COLUMNS}
        px, py, pz, e = (parts[c].astype(np.float64) for c in ("part_px", "part_py", "part_pz", "part_energy"))
        pt = np.hypot(px, py)
        ok = (pt > 0) & (e > 0)
        eta = np.where(ok, np.arcsinh(pz / np.where(ok, pt, 1.0)), 99.0)
        pjs = []
        for i in np.nonzero(ok & (np.abs(eta) <= 5.0))[0]:
            pj = fastjet.PseudoJet(float(px[i]), float(py[i]), float(pz[i]), float(e[i]))
            pj.set_user_index(int(i))
            pjs.append(pj)
        for h, code in (("b", -1), ("c", -2)):
            for hx, hy, hz, he in zip(*(t[f"gen_{h}hadron_{c}"][ev] for c in ("px", "py", "pz", "energy"))):
                g = fastjet.PseudoJet(hx * 1e-18, hy * 1e-18, hz * 1e-18, he * 1e-18)
                g.set_user_index(code)
                pjs.append(g)
        cs = fastjet.ClusterSequence(pjs, jdef)
        for j in cs.inclusive_jets(30.0):
            if abs(j.eta()) >= 2.5:
                continue
            idx = [c.user_index() for c in j.constituents()]
            real = np.array(sorted(i for i in idx if i >= 0))
            if len(real) == 0:
                continue
            flav = "b" if -1 in idx else ("c" if -2 in idx else "l")
            sub = {c: parts[c][real] for c in sr.RAW_COLUMNS}
            jet = sr.jet_kinematics(sub)
            if not (jet["pt"] > 30.0 and abs(jet["eta"]) < 2.5):
                continue
            f, v, _ = sr.features(sub, jet)
            out.append((f, v, CLASS_OF[flav], jet["pt"]))
    return out


class PaddingSafe(torch.nn.Module):
    """Replaces the 4-vectors of padded slots (mask 0) by (1, 0, 0, 1) before the ParT.

    Zero 4-vectors make the exported pair features 0/0 (atan2 is exported as a division), which
    onnxruntime turns into NaN scores for the whole jet; the published SophonAK4 is fed zero
    padding to 128 constituents, so this model must accept it too. Real constituents
    (mask 1) are untouched, so the scores are those of the plain ParT.
    """

    def __init__(self, mod):
        super().__init__()
        self.mod = mod
        self.register_buffer("pad_vector", torch.tensor([1.0, 0.0, 0.0, 1.0]).view(1, 4, 1))

    def forward(self, x, v, mask):
        v = v * mask + (1.0 - mask) * self.pad_vector
        return self.mod(x, v=v, mask=mask)


def batch(items):
    n = max(f.shape[1] for f, *_ in items)
    b = len(items)
    x = np.zeros((b, 17, n), np.float32)
    v = np.zeros((b, 4, n), np.float32)
    m = np.zeros((b, 1, n), np.float32)
    y = np.zeros(b, np.int64)
    for k, (f, vv, lab, _) in enumerate(items):
        p = f.shape[1]
        x[k, :, :p], v[k, :, :p], m[k, 0, :p], y[k] = f, vv, 1.0, lab
    return torch.from_numpy(x), torch.from_numpy(v), torch.from_numpy(m), torch.from_numpy(y)


def sums(p):
    return p[:, 0:5].sum(1), p[:, 5:10].sum(1), p[:, 10:18].sum(1) + p[:, 24:28].sum(1) + p[:, 31]


def auc(pos, neg):
    s = np.concatenate([pos, neg])
    _, inv, cnt = np.unique(s, return_inverse=True, return_counts=True)
    order = np.argsort(s, kind="stable")
    ranks = np.empty(len(s))
    ranks[order] = np.arange(1, len(s) + 1)
    ranks = np.bincount(inv, ranks)[inv] / cnt[inv]
    return float((ranks[: len(pos)].sum() - len(pos) * (len(pos) + 1) / 2) / (len(pos) * len(neg)))


def run_onnx(path, items, n_pf=None):
    import onnxruntime as ort

    opts = ort.SessionOptions()
    opts.intra_op_num_threads = 1
    opts.inter_op_num_threads = 1
    sess = ort.InferenceSession(str(path), opts, providers=["CPUExecutionProvider"])
    order = np.argsort([f.shape[1] for f, *_ in items])
    probs = np.zeros((len(items), 32), np.float32)
    for i in range(0, len(items), 64):
        sel = order[i:i + 64]
        x, v, m, _ = batch([items[k] for k in sel])
        if n_pf is not None:  # zero padding to a fixed length, as the published helper feeds
            pad = n_pf - x.shape[2]
            x, v, m = (torch.nn.functional.pad(a, (0, pad)) for a in (x, v, m))
        probs[sel] = sess.run(["softmax"], {"pf_features": x.numpy(), "pf_vectors": v.numpy(),
                                            "pf_mask": m.numpy()})[0]
    return probs, sess


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default=str(REPO / "models" / "btag_toy.onnx"))
    ap.add_argument("--work", default="/tmp/hh4b-train/btag")
    ap.add_argument("--hh4b", default=os.environ.get("HH4B", "hh4b"))
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--minutes", type=float, default=8.0, help="stop after the epoch that passes this many minutes (a safeguard; the committed model ran all epochs)")
    ap.add_argument("--epochs", type=int, default=16)
    ap.add_argument("--batch-size", type=int, default=128)
    ap.add_argument("--published", default=str(REPO.parent / "shared" / "models" / "sophonak4.onnx"),
                    help="also measure this SophonAK4 file on the same test jets (skipped if absent)")
    args = ap.parse_args()
    torch.set_num_threads(1)
    torch.set_num_interop_threads(1)
    torch.manual_seed(args.seed)
    rng = np.random.default_rng(args.seed)
    work = Path(args.work)
    work.mkdir(parents=True, exist_ok=True)

    t0 = time.time()
    train = [j for p, n, s in SAMPLES for j in jets_of(generate(args.hh4b, work, p, n, s))]
    test = [j for p, n, s in TEST_SAMPLES for j in jets_of(generate(args.hh4b, work, p, n, s))]
    t_data = time.time() - t0
    count = lambda items: {k: int(sum(1 for j in items if j[2] == c)) for k, c in CLASS_OF.items()}
    print(f"jets: train {count(train)}, test {count(test)} ({t_data:.0f} s)", flush=True)

    from weaver.nn.model.ParticleTransformer import ParticleTransformer

    model = ParticleTransformer(input_dim=17, num_classes=32, pair_input_dim=4, for_inference=False, **TINY)
    opt = torch.optim.AdamW(model.parameters(), lr=2e-3, weight_decay=1e-4)
    # class weights: equal total weight for b, c and light
    cnt = count(train)
    w = torch.ones(32)
    for k, c in CLASS_OF.items():
        w[c] = len(train) / (3 * max(cnt[k], 1))
    loss_fn = torch.nn.CrossEntropyLoss(weight=w)
    # batches of similar length (cheap padding), shuffled
    lengths = np.array([f.shape[1] for f, *_ in train])
    steps_total = args.epochs * (len(train) // args.batch_size)
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=2e-3, total_steps=steps_total, pct_start=0.1)
    t1 = time.time()
    step, epochs_done = 0, 0
    for epoch in range(args.epochs):
        noisy = lengths + rng.uniform(0, 8, len(lengths))
        order = np.argsort(noisy)
        batches = [order[i:i + args.batch_size] for i in range(0, len(order) - args.batch_size + 1, args.batch_size)]
        rng.shuffle(batches)
        model.train()
        tot = 0.0
        for b in batches:
            x, v, m, y = batch([train[k] for k in b])
            loss = loss_fn(model(x, v=v, mask=m), y)
            opt.zero_grad()
            loss.backward()
            opt.step()
            if step < steps_total - 1:
                sched.step()
            step += 1
            tot += float(loss)
        epochs_done += 1
        print(f"epoch {epoch}: loss {tot / len(batches):.4f} ({time.time() - t1:.0f} s)", flush=True)
        if time.time() - t1 > 60 * args.minutes:
            print("time budget reached", flush=True)
            break
    t_train = time.time() - t1

    torch.save(model.state_dict(), work / "btag_toy_state.pt")
    inf = PaddingSafe(ParticleTransformer(input_dim=17, num_classes=32, pair_input_dim=4, for_inference=True, **TINY))
    inf.mod.load_state_dict(model.state_dict())
    inf.eval()
    n, p = 2, 16
    x = torch.randn(n, 17, p)
    v = torch.rand(n, 4, p) + 0.1
    v[:, 3] = v[:, :3].norm(dim=1) + 0.01
    names = ["pf_features", "pf_vectors", "pf_mask"]
    torch.onnx.export(inf, (x, v, torch.ones(n, 1, p)), args.out, input_names=names,
                      output_names=["softmax"],
                      dynamic_axes={**{k: {0: "N", 2: "n_pf"} for k in names}, "softmax": {0: "N"}},
                      opset_version=14, dynamo=False)

    probs, sess = run_onnx(args.out, test)
    probs128, _ = run_onnx(args.out, test[:64], n_pf=128)
    y = np.array([j[2] for j in test])
    B, C, L = sums(probs)
    metrics = {
        "onnx": args.out,
        "bytes": Path(args.out).stat().st_size,
        "parameters": sum(q.numel() for q in inf.parameters()),
        "inputs": [(i.name, i.shape) for i in sess.get_inputs()],
        "outputs": [(o.name, o.shape) for o in sess.get_outputs()],
        "train_jets": count(train),
        "test_jets": count(test),
        "epochs": epochs_done,
        "data_seconds": t_data,
        "train_seconds": t_train,
        "auc_b_vs_light": auc(B[y == 0], B[y == 10]),
        "auc_b_vs_c": auc(B[y == 0], B[y == 5]),
        "auc_c_vs_light": auc(C[y == 5], C[y == 10]),
        "accuracy_bcl": float((np.argmax(np.stack([B, C, L], 1), 1) == y // 5).mean()),
        "real_length_vs_zero_padded_128_max_abs": float(np.abs(probs128 - probs[:64]).max()),
    }
    # torch parity, one jet at a time (no padding)
    dev = 0.0
    with torch.no_grad():
        for j in test[:16]:
            x, v, m, _ = batch([j])
            ref = inf(x, v, m).numpy()
            got = sess.run(["softmax"], {"pf_features": x.numpy(), "pf_vectors": v.numpy(), "pf_mask": m.numpy()})[0]
            dev = max(dev, float(np.abs(ref - got).max()))
    metrics["torch_vs_onnxruntime_max_abs"] = dev
    if args.published and Path(args.published).exists():
        import onnx

        def contract(path):
            g = onnx.load(path).graph
            return [(v.name, [d.dim_param or d.dim_value for d in v.type.tensor_type.shape.dim],
                     v.type.tensor_type.elem_type) for v in list(g.input) + list(g.output)]

        metrics["contract_matches_published"] = contract(args.out) == contract(args.published)
        pp, _ = run_onnx(args.published, test, n_pf=128)
        Bp, Cp, Lp = sums(pp)
        metrics["published_sophonak4_auc_b_vs_light"] = auc(Bp[y == 0], Bp[y == 10])
        metrics["published_sophonak4_auc_b_vs_c"] = auc(Bp[y == 0], Bp[y == 5])
    (work / "metrics.json").write_text(json.dumps(metrics, indent=1))
    print(json.dumps(metrics, indent=1))


if __name__ == "__main__":
    main()
