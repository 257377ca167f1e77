#!/usr/bin/env python3
"""Checks that the compact 138-class label of models/part_toy_data_config.yaml gives the same
class as the paper's nested `ak.where` label on random and edge (m_h1, m_h2) values.

    .venv/bin/python training/check_part_labels.py \
        [--paper ../shared/reference/hh4b_138cls_weaver_data_config.yaml]
"""

import argparse
from pathlib import Path

import awkward as ak
import numpy as np
import yaml

REPO = Path(__file__).resolve().parents[1]
LABEL = "gen_higgs_masses_label"
STEPS = ["gen_higgs1_cell", "gen_higgs2_cell", "gen_higgs_cell_lo", "gen_higgs_cell_hi", LABEL]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--paper", default=str(REPO.parent / "shared/reference/hh4b_138cls_weaver_data_config.yaml"))
    ap.add_argument("--toy", default=str(REPO / "models/part_toy_data_config.yaml"))
    args = ap.parse_args()
    paper = yaml.safe_load(open(args.paper))["new_variables"][LABEL]
    toy = yaml.safe_load(open(args.toy))["new_variables"]
    rng = np.random.default_rng(0)
    n = 200000
    grid = np.arange(30, 211, 10.0)  # every cell edge, and outside the range
    m1 = np.concatenate([rng.uniform(30, 210, n), np.repeat(grid, len(grid)), np.zeros(10)])
    m2 = np.concatenate([rng.uniform(30, 210, n), np.tile(grid, len(grid)), np.zeros(10)])
    pi = np.concatenate([rng.integers(0, 4, n), np.zeros(len(grid) ** 2, int), [0] * 5 + [1] * 5])
    env = dict(np=np, ak=ak, gen_higgs1_mass=ak.Array(m1), gen_higgs2_mass=ak.Array(m2),
               process_index=ak.Array(pi))
    want = ak.to_numpy(eval(paper, env))
    for k in STEPS:
        env[k] = eval(toy[k], env)
    got = ak.to_numpy(env[LABEL])
    bad = np.nonzero(want != got)[0]
    print(f"{len(got)} mass pairs, {len(np.unique(got))} classes, {len(bad)} differences")
    if len(bad):
        print("first:", m1[bad[0]], m2[bad[0]], pi[bad[0]], want[bad[0]], got[bad[0]])
        raise SystemExit(1)


if __name__ == "__main__":
    main()
