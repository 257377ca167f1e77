#!/usr/bin/env python3
"""Writes the ROOT and Parquet test fixtures of hh4b-rootio from toy events.

    .venv/bin/python rootio/scripts/make_fixtures.py [--hh4b target/release/hh4b]

Run from the repository root. It
1. runs `hh4b run rootio/scripts/fixture_jets.toml` for 150 toy hh4b and 150 toy qcd events
   (AK4 jets with SophonAK4 scores on the four leading trigger jets, AK8 jets),
2. renames the columns to the branch names of the paper's ntupler (shared/reference/MODELS.md)
   and computes HT and the ntupler's trigger flags from the jets,
3. writes the same events as `ntuple.parquet` (pyarrow) and `ntuple_uproot.root` (uproot:
   jagged branches as counted C arrays `float[npart]` with counters `npart`, `njet`, `nfj`),
4. writes small one-tree files with each compression codec (`codec_<name>.root`),
5. runs the `write_vector_fixture` example, which writes `ntuple_vector.root` with oxyroot:
   the same particle and jet branches as `std::vector<float>` / `std::vector<int>`.

To keep the files small, only particles with pT > 4 GeV are stored (the jets and the
`pfcand_sum_*` sums were made from all of them); `jet_partonFlavor` repeats the hadron
flavour (the toy has no parton matching) and the AK8 Sophon scores are -1 (not evaluated,
as the ntupler writes for jets it does not tag).
"""

import argparse
import pathlib
import subprocess
import tempfile

import awkward as ak
import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import uproot

HERE = pathlib.Path(__file__).resolve().parent
DATA = HERE.parent / "tests" / "data"
PARTICLE_PT_MIN = 4.0
PARTICLE_FLOATS = ["px", "py", "pz", "energy", "mass", "pt", "eta", "phi", "d0val", "d0err",
                   "dzval", "dzerr", "deta", "dphi", "dr"]
PARTICLE_INTS = ["charge", "pid"]
FJ_SCORES = ["sophon_probXbb", "sophon_probXcc", "sophon_probXqq", "sophon_probQCD"]


def toy_jets(hh4b: str, process: str, out: pathlib.Path) -> pa.Table:
    """Runs the jet config for one toy process and reads what it wrote."""
    subprocess.run([hh4b, "run", str(HERE / "fixture_jets.toml"), "-s",
                    f"source.process={process}", "--out", str(out), "--quiet"], check=True)
    return pq.read_table(out / "jets.parquet")


def trigger_flags(pt, eta, prob_b):
    """The ntupler's trigger logic (MODELS.md): HT, 4j, 4j3b, 4j2b per event."""
    ht, four_j, three_b, two_b = [], [], [], []
    for p, e, b in zip(pt, eta, prob_b):
        p, e, b = np.asarray(p), np.asarray(e), np.asarray(b)
        keep = (p > 30) & (np.abs(e) < 2.5)
        order = np.argsort(-p[keep], kind="stable")
        p_sel, b_sel = p[keep][order], b[keep][order]
        sum_pt = p_sel.sum(dtype=np.float64)
        ht.append(np.float32(sum_pt))
        lead = len(p_sel) >= 4 and all(p_sel[:4] > [75, 60, 45, 40])
        four_j.append(bool(lead and sum_pt > 330))
        three_b.append(bool(four_j[-1] and (b_sel[:4] > 0.0243).sum() >= 3))
        two_b.append(bool(four_j[-1] and (b_sel[:4] > 0.643).sum() >= 2))
    return np.array(ht, np.float32), np.array(four_j), np.array(three_b), np.array(two_b)


def boosted_flag(pt, trmass):
    """HT of AK8 jets above 200 GeV over 800 GeV and the leading one's trimmed mass over 50."""
    out = []
    for p, m in zip(pt, trmass):
        p, m = np.asarray(p), np.asarray(m)
        sel = p > 200
        out.append(bool(p[sel].sum() > 800 and len(p) > 0 and m[np.argmax(p)] > 50))
    return np.array(out)


def dense(x):
    """The array without its option type (framework products are nullable; these have no null)."""
    if x.ndim == 1:
        return x
    flat = ak.flatten(x)
    assert not ak.any(ak.is_none(flat)), "a product has nulls"
    return ak.unflatten(ak.to_numpy(ak.fill_none(flat, 0)), ak.num(x))


def ntuple(t: pa.Table):
    """The ntupler's branches: scalars (name -> numpy) and jagged groups (prefix -> fields)."""
    a = {name: dense(ak.from_arrow(t.column(name).combine_chunks())) for name in t.column_names}
    keep = a["part_pt"] > PARTICLE_PT_MIN
    particles = {f: ak.values_astype(a[f"part_{f}"][keep], np.float32) for f in PARTICLE_FLOATS}
    particles.update({f: ak.values_astype(a[f"part_{f}"][keep], np.int32) for f in PARTICLE_INTS})
    ht, four_j, three_b, two_b = trigger_flags(
        ak.to_list(a["ak4.pt"]), ak.to_list(a["ak4.eta"]), ak.to_list(a["sophon.prob_b"]))
    scalars = {"event": ak.to_numpy(a["event"]).astype(np.int64)}
    scalars.update({n: ak.to_numpy(a[n]).astype(np.float32)
                    for n in t.column_names if n.startswith("pfcand_sum_")})
    scalars.update({
        "HT": ht,
        "pass_selection": four_j,
        "pass_4j3b_selection": three_b,
        "pass_4j2b_selection": two_b,
        "pass_boosted_trigger": boosted_flag(ak.to_list(a["ak8.pt"]),
                                             ak.to_list(a["ak8.trimmed_mass"])),
    })
    scalars.update({n: ak.to_numpy(a[n]).astype(np.float32)
                    for n in t.column_names if n.startswith("gen_higgs") or n == "gen_dihiggs_mass"})
    scalars["process_index"] = ak.to_numpy(a["process_index"]).astype(np.int32)
    flavour = ak.values_astype(a["ak4.hadron_flavour"], np.int32)
    jets = {
        "pt": a["ak4.pt"], "eta": a["ak4.eta"], "phi": a["ak4.phi"],
        "energy": a["ak4.energy"], "mass": a["ak4.mass"],
        "hadronFlavor": flavour, "partonFlavor": flavour,
        "nparticles": ak.values_astype(a["ak4.n_constituents"], np.int32),
        "sophonAK4_probB": a["sophon.prob_b"], "sophonAK4_probC": a["sophon.prob_c"],
        "sophonAK4_probL": a["sophon.prob_l"],
    }
    fat = {"pt": a["ak8.pt"], "eta": a["ak8.eta"], "phi": a["ak8.phi"],
           "energy": a["ak8.energy"], "mass": a["ak8.mass"], "sdmass": a["ak8.sd_mass"],
           "trmass": a["ak8.trimmed_mass"]}
    fat.update({s: ak.values_astype(ak.zeros_like(a["ak8.pt"]) - 1, np.float32) for s in FJ_SCORES})
    return scalars, {"part": particles, "jet": jets, "fj": fat}


def write_parquet(path, scalars, groups):
    columns = {n: pa.array(v) for n, v in scalars.items()}
    for prefix, fields in groups.items():
        columns.update({f"{prefix}_{f}": ak.to_arrow(v, list_to32=True, extensionarray=False)
                        for f, v in fields.items()})
    pq.write_table(pa.table(columns), path, compression="zstd", compression_level=19)


def write_root(path, scalars, groups, compression):
    branches = dict(scalars)
    branches.update({prefix: ak.zip(fields) for prefix, fields in groups.items()})
    with uproot.recreate(path, compression=compression) as f:
        f.mktree("tree", branch_types(branches))
        f["tree"].extend(branches)


def branch_types(branches):
    """The types `mktree` needs (a plain assignment would write an RNTuple, not a TTree)."""
    return {k: v.type.content if isinstance(v, ak.Array) else v.dtype for k, v in branches.items()}


def write_codecs():
    """One small tree per codec: a float and an int scalar, a jagged float and int branch."""
    n = 500
    x = np.arange(n, dtype=np.float32) * 0.5
    v = ak.Array([[i + 0.25 * k for k in range(i % 7)] for i in range(n)])
    branches = {"x": x, "i": np.arange(n, dtype=np.int32) * 3,
                "v": ak.values_astype(v, np.float32), "w": ak.values_astype(v * 4, np.int32)}
    codecs = {"zlib": uproot.ZLIB(4), "lz4": uproot.LZ4(4), "lzma": uproot.LZMA(4),
              "zstd": uproot.ZSTD(4)}
    for name, c in codecs.items():
        with uproot.recreate(DATA / f"codec_{name}.root", compression=c) as f:
            f.mktree("tree", branch_types(branches))
            for start in range(0, n, 200):
                f["tree"].extend({k: val[start:start + 200] for k, val in branches.items()})


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--hh4b", default="target/release/hh4b", help="the hh4b binary")
    args = p.parse_args()
    DATA.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        tables = [toy_jets(args.hh4b, proc, pathlib.Path(tmp) / proc) for proc in ("hh4b", "qcd")]
    scalars, groups = ntuple(pa.concat_tables(tables))
    write_parquet(DATA / "ntuple.parquet", scalars, groups)
    write_root(DATA / "ntuple_uproot.root", scalars, groups, uproot.ZLIB(6))
    write_codecs()
    subprocess.run(["cargo", "run", "--quiet", "-p", "hh4b-rootio", "--example",
                    "write_vector_fixture", "--", str(DATA / "ntuple.parquet"),
                    str(DATA / "ntuple_vector.root")], check=True)
    for f in sorted(DATA.iterdir()):
        print(f"{f.stat().st_size:>9}  {f.relative_to(HERE.parent.parent)}")


if __name__ == "__main__":
    main()
