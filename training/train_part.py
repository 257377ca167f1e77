#!/usr/bin/env python3
"""Trains one toy event-level ParT with weaver-core on one CPU thread, exports it to ONNX like
training/export_part.py, and measures it with onnxruntime on the test files.

    training/train_part.sh SEED            (the usual entry point; see models/README.md)
    .venv/bin/python training/train_part.py --seed 1 --data /tmp/hh4b-train/part \
        --work /tmp/hh4b-train/part_seed1 --out models/part_toy_seed1.onnx

Stages (all run by default; `--stages export,eval` redoes the later ones):
- train: weaver's own training loop (`weaver.train.main`) with training/part_toy_net.py and
  models/part_toy_data_config.yaml on the train_{h1h2,qcd,ttbar}*.parquet files of --data
  (made by training/make_part_data.sh); 10% of them validate, the best epoch is kept.
- export: the best weights into `ParticleTransformer(for_inference=True)` (softmax output),
  `torch.onnx.export` with opset 14, the legacy exporter, inputs pf_features [N, 19, n_pf],
  pf_vectors [N, 4, n_pf], pf_mask [N, 1, n_pf], output softmax [N, 138], N and n_pf dynamic.
- eval: the test_*.parquet files through weaver's data pipeline (the same data config),
  onnxruntime on the exported file; checks it against torch on a few events (also at a
  shorter n_pf), and writes the accuracies, the AUC of D = sum of the 136 mass-class scores
  for h1h2 (in range) vs QCD and the test sizes to --work/metrics.json (quoted in
  models/README.md).
"""

import argparse
import json
import os
import random
import shutil
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
DATA_CONFIG = REPO / "models" / "part_toy_data_config.yaml"
NETWORK = HERE / "part_toy_net.py"
N_MASS = 136


def set_threads(n):
    os.environ.setdefault("OMP_NUM_THREADS", str(n))
    os.environ.setdefault("MKL_NUM_THREADS", str(n))
    os.environ.setdefault("OPENBLAS_NUM_THREADS", str(n))
    import torch

    torch.set_num_threads(n)
    try:
        torch.set_num_interop_threads(1)
    except RuntimeError:
        pass


def seed_all(seed):
    import numpy as np
    import torch

    random.seed(seed)
    np.random.seed(seed)
    torch.manual_seed(seed)


def class_counts(args):
    """Events per class (138) in the training files (their validation share included), labelled
    by the data config's own expressions: what `part_toy_net.flat_prior_weights` flattens."""
    import glob

    import awkward as ak
    import numpy as np
    import pyarrow.parquet as pq
    import yaml

    new_variables = yaml.safe_load(open(DATA_CONFIG))["new_variables"]
    steps = ["gen_higgs1_cell", "gen_higgs2_cell", "gen_higgs_cell_lo", "gen_higgs_cell_hi", "gen_higgs_masses_label"]
    counts = np.zeros(N_MASS + 2, dtype=np.int64)
    for f in sorted(glob.glob(f"{args.data}/train_*.parquet")):
        t = pq.read_table(f, columns=["gen_higgs1_mass", "gen_higgs2_mass", "process_index"])
        env = dict(np=np, ak=ak, **{c: ak.Array(t[c].to_numpy()) for c in t.column_names})
        for k in steps:
            env[k] = eval(new_variables[k], env)
        counts += np.bincount(ak.to_numpy(env[steps[-1]]).astype(np.int64), minlength=N_MASS + 2)
    return counts.tolist()


def train(args, work):
    from weaver import train as wtrain

    counts_file = work / "class_counts.json"
    counts_file.write_text(json.dumps(class_counts(args)))

    # weaver may write files next to its data config: give it a private copy.
    cfg = work / "data_config.yaml"
    shutil.copy(DATA_CONFIG, cfg)
    files = [f"{p}:{args.data}/train_{p}*.parquet" for p in ("h1h2", "qcd", "ttbar")]
    argv = [
        "weaver",
        "--data-train", *files,
        "--data-config", str(cfg),
        "--network-config", str(NETWORK),
        "--model-prefix", str(work / "net"),
        "--in-memory",
        "--fetch-step", "1",
        "--train-val-split", "0.9",
        "--num-workers", "0",
        "--gpus", "",
        "--batch-size", str(args.batch_size),
        "--start-lr", str(args.lr),
        "--optimizer", "ranger",
        "--lr-scheduler", "flat+decay",
        "--num-epochs", str(args.epochs),
        "--samples-per-epoch", str(args.samples_per_epoch),
        "--samples-per-epoch-val", str(args.samples_per_epoch_val),
        "--log-file", str(work / "train.log"),
        "--network-option", "mass_sigma", str(args.mass_sigma),
        "--network-option", "mass_regression", str(args.mass_regression),
        "--network-option", "max_class_weight", str(args.max_class_weight),
        *(["--network-option", "class_counts_file", repr(str(counts_file))] if args.flat_prior else []),
    ]
    if args.demo:
        argv.append("--demo")
    sys.argv = argv
    seed_all(args.seed)
    t0 = time.time()
    wtrain.main()
    return time.time() - t0


def load_inference_model(work):
    import torch

    sys.path.insert(0, str(HERE))
    from part_toy_net import build

    state = torch.load(work / "net_best_epoch_state.pt", map_location="cpu", weights_only=True)
    state = {k[len("mod."):]: v for k, v in state.items() if k.startswith("mod.")}
    model = build(for_inference=True)
    model.load_state_dict(state)
    return model.eval()


def export(work, out):
    import torch

    model = load_inference_model(work)  # puts training/ on the path
    from export_part import export_onnx

    torch.manual_seed(0)
    export_onnx(model, out, 19)
    n_params = sum(q.numel() for q in model.parameters())
    print(f"wrote {out}: {n_params} parameters, {out.stat().st_size} bytes")
    return n_params


def mass_estimates(scores):
    """Per event (m_lo, m_hi) from the 136 mass-class scores: the max-bin cell centres, and the
    score-weighted means of the cell centres."""
    import numpy as np

    sys.path.insert(0, str(HERE))
    from part_toy_net import MASS_CELLS

    centre = lambda c: 45.0 + 10.0 * np.asarray(c, float)
    lo, hi = centre([c[0] for c in MASS_CELLS]), centre([c[1] for c in MASS_CELLS])
    k = scores[:, :N_MASS].argmax(axis=1)
    w = scores[:, :N_MASS] / scores[:, :N_MASS].sum(axis=1, keepdims=True)
    return lo[k], hi[k], w @ lo, w @ hi


def test_arrays(args, procs=("h1h2", "qcd", "ttbar")):
    """The test files of `procs` through weaver's pipeline: model inputs, labels, observers."""
    import numpy as np
    from weaver.utils.dataset import SimpleIterDataset

    out = {}
    for proc in procs:
        ds = SimpleIterDataset(
            {proc: [f"{args.data}/test_{proc}.parquet"]},
            str(DATA_CONFIG),
            for_training=False,
            load_range_and_fraction=((0, 1), 1, 1),
            fetch_by_files=True,
            fetch_step=1,
            async_load=False,
            name="test",
        )
        xs, ys, zs = {}, [], []
        for X, y, Z in ds:
            for k, a in X.items():
                xs.setdefault(k, []).append(a)
            ys.append(y["truth_label"])
            zs.append(Z)
            if args.max_test and len(ys) >= args.max_test:
                break
        out[proc] = (
            {k: np.stack(a).astype(np.float32) for k, a in xs.items()},
            np.array(ys).astype(np.int64),
            {k: np.array([z[k] for z in zs]) for k in zs[0]},
        )
    return out


def auc(pos, neg):
    import numpy as np

    s = np.concatenate([pos, neg])
    order = np.argsort(s, kind="stable")
    ranks = np.empty(len(s))
    ranks[order] = np.arange(1, len(s) + 1)
    # average ranks of ties
    _, inv, cnt = np.unique(s, return_inverse=True, return_counts=True)
    sums = np.bincount(inv, ranks)
    ranks = sums[inv] / cnt[inv]
    return float((ranks[: len(pos)].sum() - len(pos) * (len(pos) + 1) / 2) / (len(pos) * len(neg)))


def evaluate(args, work, out):
    import numpy as np
    import onnxruntime as ort
    import torch

    opts = ort.SessionOptions()
    opts.intra_op_num_threads = 1
    opts.inter_op_num_threads = 1
    sess = ort.InferenceSession(str(out), opts, providers=["CPUExecutionProvider"])
    ins = [(i.name, i.shape) for i in sess.get_inputs()]
    outs = [(o.name, o.shape) for o in sess.get_outputs()]
    names = ["pf_features", "pf_vectors", "pf_mask"]
    data = test_arrays(args)
    t0 = time.time()
    scores, labels, proc_of = [], [], []
    for proc, (X, y, Z) in data.items():
        for i in range(0, len(y), 256):
            feed = {k: X[k][i:i + 256] for k in names}
            scores.append(sess.run(["softmax"], feed)[0])
        labels.append(y)
        proc_of += [proc] * len(y)
    t_ort = time.time() - t0
    scores = np.concatenate(scores)
    labels = np.concatenate(labels)
    proc_of = np.array(proc_of)
    n_events = len(labels)
    # parity with torch on a few events, at 128 particles and at a shorter length
    model = load_inference_model(work)
    X, _, _ = data["h1h2"]
    parity = 0.0
    for p in (128, 40):
        feed = {k: X[k][:8, :, :p].copy() for k in names}
        with torch.no_grad():
            ref = model(*[torch.from_numpy(feed[k]) for k in names]).numpy()
        got = sess.run(["softmax"], feed)[0]
        parity = max(parity, float(np.abs(ref - got).max()))
    d = scores[:, :N_MASS].sum(axis=1)
    pred = scores.argmax(axis=1)
    sig = (proc_of == "h1h2") & (labels < N_MASS)
    qcd = proc_of == "qcd"
    tt = proc_of == "ttbar"
    # the three-way accuracy: signal (any mass class) / QCD / other
    group = np.where(labels < N_MASS, 0, labels - N_MASS + 1)
    pgroup = np.where(pred < N_MASS, 0, pred - N_MASS + 1)
    # neighbouring cells: predicted (lo, hi) within one cell of the truth in both
    from part_toy_net import MASS_CELLS  # load_inference_model put training/ on the path

    near = np.array([
        l < N_MASS and q < N_MASS
        and abs(MASS_CELLS[l][0] - MASS_CELLS[q][0]) <= 1 and abs(MASS_CELLS[l][1] - MASS_CELLS[q][1]) <= 1
        for l, q in zip(labels, pred)
    ])
    lo_hat, hi_hat, lo_mean, hi_mean = mass_estimates(scores)
    gm = np.stack([data["h1h2"][2]["gen_higgs1_mass"], data["h1h2"][2]["gen_higgs2_mass"]], 1)
    gm = np.concatenate([gm, np.zeros((n_events - len(gm), 2))])
    lo_true, hi_true = gm.min(axis=1), gm.max(axis=1)
    # where the toy hh4b (125, 125) and zz4b (91, 91) events land, as the analysis sees them
    peaks = {}
    for proc, (X, _, _) in test_arrays(args, ("hh4b", "zz4b")).items():
        ps = np.concatenate([sess.run(["softmax"], {k: X[k][i:i + 256] for k in names})[0]
                            for i in range(0, len(X["pf_mask"]), 256)])
        for name, v in zip(("maxbin_mlo", "maxbin_mhi", "mean_mlo", "mean_mhi"), mass_estimates(ps)):
            peaks[f"{proc}_{name}_median_gev"] = float(np.median(v))
        peaks[f"{proc}_events"] = len(ps)
    m = {
        **peaks,
        "mean_mlo_corr": float(np.corrcoef(lo_mean[sig], lo_true[sig])[0, 1]),
        "mean_mhi_corr": float(np.corrcoef(hi_mean[sig], hi_true[sig])[0, 1]),
        "mean_mlo_mean_abs_dev_gev": float(np.abs(lo_mean[sig] - lo_true[sig]).mean()),
        "mean_mhi_mean_abs_dev_gev": float(np.abs(hi_mean[sig] - hi_true[sig]).mean()),
        "maxbin_mlo_corr": float(np.corrcoef(lo_hat[sig], lo_true[sig])[0, 1]),
        "maxbin_mhi_corr": float(np.corrcoef(hi_hat[sig], hi_true[sig])[0, 1]),
        "maxbin_mlo_mean_abs_dev_gev": float(np.abs(lo_hat[sig] - lo_true[sig]).mean()),
        "maxbin_mhi_mean_abs_dev_gev": float(np.abs(hi_hat[sig] - hi_true[sig]).mean()),
        "onnx": str(out.relative_to(REPO)) if out.is_relative_to(REPO) else str(out),
        "bytes": out.stat().st_size,
        "inputs": ins,
        "outputs": outs,
        "test_events": {p: int((proc_of == p).sum()) for p in data},
        "accuracy_138": float((pred == labels).mean()),
        "accuracy_3group": float((pgroup == group).mean()),
        "accuracy_3group_summed": float((np.stack([d, scores[:, N_MASS], scores[:, N_MASS + 1]], 1).argmax(1) == group).mean()),
        "signal_cell_accuracy": float((pred[sig] == labels[sig]).mean()),
        "signal_cell_within_one": float(near[sig].mean()),
        "auc_d_h1h2_vs_qcd": auc(d[sig], d[qcd]),
        "auc_d_h1h2_vs_ttbar": auc(d[sig], d[tt]),
        "auc_dqcd_h1h2_vs_qcd": auc((d / (d + scores[:, N_MASS]))[sig], (d / (d + scores[:, N_MASS]))[qcd]),
        "softmax_sum_max_dev": float(np.abs(scores.sum(axis=1) - 1).max()),
        "torch_vs_onnxruntime_max_abs": parity,
        "onnxruntime_ms_per_event_1thread_n128": 1000 * t_ort / n_events,
    }
    return m


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seed", type=int, required=True)
    ap.add_argument("--data", default="/tmp/hh4b-train/part")
    ap.add_argument("--work", default=None)
    ap.add_argument("--out", default=None)
    ap.add_argument("--epochs", type=int, default=4)
    ap.add_argument("--samples-per-epoch", type=int, default=16000)
    ap.add_argument("--samples-per-epoch-val", type=int, default=4000)
    ap.add_argument("--batch-size", type=int, default=64)
    ap.add_argument("--lr", type=float, default=2e-3)
    ap.add_argument("--mass-sigma", type=float, default=1.0,
                    help="spread the mass-class targets over neighbouring cells with a Gaussian of this many cells (0: one-hot)")
    ap.add_argument("--mass-regression", type=float, default=0.2,
                    help="weight of the pull of the mean predicted mass cell towards the gen cell (0: none)")
    ap.add_argument("--no-flat-prior", dest="flat_prior", action="store_false",
                    help="do not weigh the mass classes to a flat prior (see part_toy_net.flat_prior_weights)")
    ap.add_argument("--max-class-weight", type=float, default=20.0)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--max-test", type=int, default=0, help="at most this many test events per process (0 = all)")
    ap.add_argument("--stages", default="train,export,eval")
    ap.add_argument("--demo", action="store_true", help="weaver --demo (a quick smoke run)")
    args = ap.parse_args()
    set_threads(args.threads)
    work = Path(args.work or f"/tmp/hh4b-train/part_seed{args.seed}")
    work.mkdir(parents=True, exist_ok=True)
    out = Path(args.out or REPO / "models" / f"part_toy_seed{args.seed}.onnx").resolve()
    stages = args.stages.split(",")
    metrics_file = work / "metrics.json"
    metrics = json.loads(metrics_file.read_text()) if metrics_file.exists() else {}
    metrics.update(seed=args.seed, epochs=args.epochs, samples_per_epoch=args.samples_per_epoch,
                   batch_size=args.batch_size, start_lr=args.lr, mass_sigma=args.mass_sigma,
                   mass_regression=args.mass_regression, flat_prior=args.flat_prior,
                   max_class_weight=args.max_class_weight,
                   threads=args.threads)
    if "train" in stages:
        metrics["train_seconds"] = train(args, work)
    if "export" in stages:
        metrics["parameters"] = export(work, out)
    if "eval" in stages:
        metrics.update(evaluate(args, work, out))
    metrics_file.write_text(json.dumps(metrics, indent=1))
    print(json.dumps(metrics, indent=1))


if __name__ == "__main__":
    main()
