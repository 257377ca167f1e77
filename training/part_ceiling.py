#!/usr/bin/env python3
"""The ceiling of the mass readout: the masses of the particles the model sees (the first 128
of training/part_tensors.py's .npz), assigned to the two bosons by the toy's truth, against the
gen masses. No model is involved: a perfect assignment can do no better than this.

    .venv/bin/python training/part_ceiling.py /tmp/hh4b-train/part3/test_h1h2.npz ...
"""

import sys

import numpy as np


def truth_masses(z):
    """[N, 2] masses (GeV) of the particles whose truth is boson 1 and boson 2."""
    v = z["pf_vectors"].astype(np.float64) * z["pf_mask"]  # [N, 4, P]; padded slots are copies
    out = []
    for boson in (1, 2):
        p = (v * (z["particle_boson"][:, None, :] == boson)).sum(2)
        out.append(np.sqrt(np.clip(p[:, 3] ** 2 - (p[:, :3] ** 2).sum(1), 0, None)))
    return np.stack(out, 1)


def main():
    for f in sys.argv[1:]:
        with np.load(f) as z:
            m = truth_masses(z)
            gen = np.stack([z["gen_higgs1_mass"], z["gen_higgs2_mass"]], 1)
        dm = (m - gen).ravel()
        q16, q50, q84 = np.percentile(dm, [16, 50, 84])
        print(f"{f}: {len(m)} events; truth-assigned mass - gen mass: median {q50:+.1f} GeV, "
              f"half the central 68% {(q84 - q16) / 2:.1f} GeV; medians (m1, m2) = "
              f"({np.median(m[:, 0]):.1f}, {np.median(m[:, 1]):.1f}) GeV")


if __name__ == "__main__":
    main()
