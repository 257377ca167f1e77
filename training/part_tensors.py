#!/usr/bin/env python3
"""Tensorises the toy ParT's Parquet files once: the model inputs exactly as weaver's pipeline
makes them from models/part_toy_data_config.yaml (the same features the Rust ParTClassifier
builds), the 138-class label, the gen masses, and each particle's truth (from
`gen_part_parton` and `gen_parton_mother`, training only): the boson's decay quark it comes
from, and the boson.

    .venv/bin/python training/part_tensors.py /tmp/hh4b-train/part3/train_h1h2.parquet ...

writes NAME.npz next to each NAME.parquet (skipped when it is newer than the Parquet file).
Arrays: pf_features [N, 19, 128], pf_vectors [N, 4, 128], pf_mask [N, 1, 128] (float32),
truth_label [N], particle_truth [N, 128] (int8: k + 1 for the boson's quark k, 0 neither),
particle_boson [N, 128] (int8: 1 or 2, 0 neither), gen_higgs1_mass, gen_higgs2_mass,
process_index [N].
"""

import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
DATA_CONFIG = REPO / "models" / "part_toy_data_config.yaml"
INPUTS = ("pf_features", "pf_vectors", "pf_mask")


def weaver_arrays(parquet):
    """The data config's inputs, label and observers of every event of `parquet`, in file order."""
    from weaver.utils.dataset import SimpleIterDataset

    ds = SimpleIterDataset(
        {"all": [str(parquet)]},
        str(DATA_CONFIG),
        for_training=False,
        load_range_and_fraction=((0, 1), 1, 1),
        fetch_by_files=True,
        fetch_step=1,
        async_load=False,
        name="tensorise",
    )
    xs, ys, zs = {k: [] for k in INPUTS}, [], []
    for X, y, Z in ds:
        for k in INPUTS:
            xs[k].append(X[k])
        ys.append(y["truth_label"])
        zs.append(Z)
    out = {k: np.stack(a).astype(np.float32) for k, a in xs.items()}
    out["truth_label"] = np.asarray(ys, dtype=np.int64)
    for k in zs[0]:
        out[k] = np.asarray([z[k] for z in zs])
    return out


def particle_truth(parquet, length):
    """Two [N, length] int8 arrays, zero beyond an event's particles: `quark`, k + 1 where a
    particle comes from the toy's parton k and that parton from a boson (resonance 0 or 1), else
    0; `boson`, 1 or 2 for the boson (resonance 0 or 1) it comes from, else 0."""
    import pyarrow.parquet as pq

    t = pq.read_table(parquet, columns=["gen_part_parton", "gen_parton_mother"])
    parton = t["gen_part_parton"].combine_chunks()
    mother = t["gen_parton_mother"].combine_chunks()
    p_off, p_val = parton.offsets.to_numpy(), parton.values.to_numpy()
    m_off, m_val = mother.offsets.to_numpy(), mother.values.to_numpy()
    quark = np.zeros((len(t), length), dtype=np.int8)
    boson = np.zeros((len(t), length), dtype=np.int8)
    for ev in range(len(t)):
        p = p_val[p_off[ev]:p_off[ev + 1]][:length]
        m = m_val[m_off[ev]:m_off[ev + 1]]
        if len(m):
            from_boson = np.where(p >= 0, m[np.clip(p, 0, None)], -1)
            hit = (from_boson == 0) | (from_boson == 1)
            quark[ev, : len(p)] = np.where(hit, p + 1, 0)
            boson[ev, : len(p)] = np.where(hit, from_boson + 1, 0)
    return quark, boson


def tensorise(parquet):
    parquet = Path(parquet)
    target = parquet.with_suffix(".npz")
    if target.exists() and target.stat().st_mtime > max(parquet.stat().st_mtime, Path(__file__).stat().st_mtime):
        print(f"have {target}")
        return target
    arrays = weaver_arrays(parquet)
    truth, boson = particle_truth(parquet, arrays["pf_mask"].shape[2])
    # the two readers must see the same events in the same order: every truth label sits on a
    # real particle
    if len(truth) != len(arrays["truth_label"]) or (truth.astype(bool) & (arrays["pf_mask"][:, 0] == 0)).any():
        sys.exit(f"{parquet}: weaver's events and the truth columns do not line up")
    arrays["particle_truth"] = truth
    arrays["particle_boson"] = boson
    partial = target.with_suffix(".partial.npz")
    np.savez(partial, **arrays)
    partial.rename(target)
    print(f"wrote {target}: {len(truth)} events")
    return target


if __name__ == "__main__":
    for f in sys.argv[1:]:
        tensorise(f)
