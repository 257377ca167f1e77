#!/usr/bin/env python3
"""scipy reference for hh4b-massfit's two-stage DCB fit.

Generates 200 synthetic score vectors deterministically, fits each with scipy
`curve_fit(method="trf")` using the same model, bounds, starts and two-stage logic as the
Rust crate (massfit/src/fit.rs, model.rs), and writes the inputs and scipy's results to
massfit/tests/fixtures/scipy_reference.json.

    python massfit/scripts/scipy_reference.py            # regenerate the fixture
    python massfit/scripts/scipy_reference.py --bench    # time scipy on the fixture's events

The model is evaluated at the 256 cell centres, as in Rust.
"""

import argparse
import json
import math
import pathlib
import sys
import time

import numpy as np
from scipy.optimize import curve_fit

FIXTURE = pathlib.Path(__file__).resolve().parents[1] / "tests" / "fixtures" / "scipy_reference.json"
N = 16
CENTRES = 40.0 + 10.0 * (np.arange(N) + 0.5)
X = np.repeat(CENTRES, N)  # cell (i, j) -> x = centre(i), y = centre(j), row-major
Y = np.tile(CENTRES, N)
ALL = np.arange(N * N)

# Bounds, as in model.rs (PEAK_LOWER/UPPER, BACKGROUND_LOWER/UPPER).
Q = math.pi / 4
PEAK_LO = [0.0, 20.0, 20.0, 2.5, 2.5, -Q, 0.5, 1.5, 0.5, 1.5]
PEAK_HI = [np.inf, 220.0, 220.0, 50.0, 50.0, Q, 3.0, 10.0, 3.0, 10.0]
BG_LO = [0.0, 40.0, 40.0, -0.01, -0.01, -0.5, -0.5]
BG_HI = [np.inf, 200.0, 200.0, 0.01, 0.01, 0.5, 0.5]
# FitConfig::default().
START_SIGMA, START_ALPHA, START_N = 15.0, 1.5, 3.0
MASK_MIN, MASK_SIGMAS, SEC_THRESHOLD, SEC_SIGMAS = 15.0, 2.0, 0.05, (5.0, 10.0, 20.0)


def dcb(t, a_lo, n_lo, a_hi, n_hi):
    """1D double-sided crystal ball, peak value 1, continuous power-law tails."""
    out = np.exp(-0.5 * t * t)
    lo = t < -a_lo
    hi = t > a_hi
    for mask, w, a, n in ((lo, -t, a_lo, n_lo), (hi, t, a_hi, n_hi)):
        if np.any(mask):
            z = 1.0 + a * (w[mask] - a) / n
            out[mask] = np.exp(-0.5 * a * a - n * np.log(z))
    return out


def peak_term(x, y, amp, m1, m2, s1, s2, th, a_lo, n_lo, a_hi, n_hi):
    dx, dy = x - m1, y - m2
    c, s = math.cos(th), math.sin(th)
    u = dx * c + dy * s
    v = -dx * s + dy * c
    return amp * dcb(u / s1, a_lo, n_lo, a_hi, n_hi) * dcb(v / s2, a_lo, n_lo, a_hi, n_hi)


def peak_pair(x, y, *p):
    return peak_term(x, y, *p) + peak_term(y, x, *p)


def background(x, y, amp, xc, yc, sx, sy, lx, ly):
    b = lambda x, y: 1.0 + sx * (x - xc) + sy * (y - yc) + lx * np.log(x / xc) + ly * np.log(y / yc)
    return amp * (b(x, y) + b(y, x))


def full_model(cells, *p):
    x, y = X[cells.astype(int)], Y[cells.astype(int)]
    return peak_pair(x, y, *p[:10]) + background(x, y, *p[10:])


def peak_model(cells, *p):
    return peak_pair(X[cells.astype(int)], Y[cells.astype(int)], *p)


def grid_from_scores(scores):
    h = np.zeros((N, N))
    k = 0
    for i in range(N):
        for j in range(i, N):
            h[i, j] = scores[k]
            k += 1
    g = 0.5 * (h + h.T)
    return (g / g.sum()).ravel()


def max_cell(data):
    best, bv = (0, 0), -np.inf
    for i in range(N):
        for j in range(i, N):
            if data[i * N + j] > bv:
                bv, best = data[i * N + j], (i, j)
    return best


def start_peak(amp, i, j, sigma):
    return [amp, CENTRES[i], CENTRES[j], sigma, sigma, 0.0, START_ALPHA, START_N, START_ALPHA, START_N]


def chi2_of(f, cells, target, p):
    r = f(cells.astype(float), *p) - target[cells]
    return float(r @ r)


def fit_full(data, p0, lo, hi):
    """Peak pair + background on all cells; `lo == hi` entries are held fixed."""
    p0, lo, hi = np.array(p0, float), np.array(lo, float), np.array(hi, float)
    free = lo < hi
    p0 = np.clip(p0, lo, hi)

    def f(cells, *q):
        p = p0.copy()
        p[free] = q
        return full_model(cells, *p)

    q, _ = curve_fit(f, ALL.astype(float), data, p0=p0[free], bounds=(lo[free], hi[free]), method="trf")
    p = p0.copy()
    p[free] = q
    return p, chi2_of(full_model, ALL, data, p)


def fit_secondary(data, p):
    residual = data - full_model(ALL.astype(float), *p)
    m1, m2, s1, s2 = p[1], p[2], p[3], p[4]
    radius = max(MASK_MIN, MASK_SIGMAS * max(s1, s2))
    masked = (np.hypot(X - m1, Y - m2) <= radius) | (np.hypot(X - m2, Y - m1) <= radius)
    unmasked = np.flatnonzero(~masked)
    threshold = SEC_THRESHOLD * data.max()
    best, bv = None, None
    um = set(unmasked.tolist())
    for c in unmasked:
        i, j = divmod(int(c), N)
        v = residual[c]
        if i > j or v < threshold or v <= 0.0 or (bv is not None and v <= bv):
            continue
        ok = all(
            residual[a * N + b] <= v
            for a in range(max(i - 1, 0), min(i + 1, N - 1) + 1)
            for b in range(max(j - 1, 0), min(j + 1, N - 1) + 1)
            if a * N + b != c and a * N + b in um
        )
        if ok:
            best, bv = (i, j), v
    if best is None:
        return None
    i, j = best
    fits = []
    for sigma in SEC_SIGMAS:
        try:
            q, _ = curve_fit(peak_model, unmasked.astype(float), residual[unmasked],
                             p0=start_peak(bv, i, j, sigma), bounds=(PEAK_LO, PEAK_HI), method="trf")
        except (RuntimeError, ValueError):
            continue
        fits.append((chi2_of(peak_model, unmasked, residual, q), q))
    return min(fits, key=lambda t: t[0]) if fits else None


def inside(p):
    return 40.0 <= p[1] <= 200.0 and 40.0 <= p[2] <= 200.0


def fit_event(scores):
    data = grid_from_scores(scores)
    i, j = max_cell(data)
    srt = np.sort(data)
    bg0 = [0.25 * (srt[127] + srt[128]), 80.0, 160.0, 0.0, 0.0, 0.0, 0.0]
    try:
        p, chi2 = fit_full(data, start_peak(data[i * N + j], i, j, START_SIGMA) + bg0,
                           PEAK_LO + BG_LO, PEAK_HI + BG_HI)
    except (RuntimeError, ValueError):
        return {"status": "failed", "chi2": None, "m1": float(CENTRES[i]), "m2": float(CENTRES[j]),
                "exchanged": False, "secondary_chi2": None}
    sec = fit_secondary(data, p)
    exchanged = False
    if sec is not None and not inside(p) and inside(sec[1]):
        shape = list(sec[1])
        lo, hi = list(shape), list(shape)
        lo[0], hi[0] = PEAK_LO[0], PEAK_HI[0]
        try:
            p, chi2 = fit_full(data, shape + list(p[10:]), lo + BG_LO, hi + BG_HI)
            sec = fit_secondary(data, p)
            exchanged = True
        except (RuntimeError, ValueError):
            pass
    return {"status": "converged", "chi2": chi2, "m1": float(min(p[1], p[2])), "m2": float(max(p[1], p[2])),
            "exchanged": exchanged, "secondary_chi2": None if sec is None else sec[0]}


def generate(n_events=200, seed=20260613):
    """Synthetic events: single, double, near-diagonal and edge peaks over a smooth background."""
    rng = np.random.default_rng(seed)
    kinds = ["single", "double", "diagonal", "edge"]
    events = []
    for k in range(n_events):
        kind = kinds[k % 4]

        def rand_peak(amp, m1, m2):
            return [amp, m1, m2, rng.uniform(6, 18), rng.uniform(6, 18), rng.uniform(-0.4, 0.4),
                    rng.uniform(0.8, 2.5), rng.uniform(2, 8), rng.uniform(0.8, 2.5), rng.uniform(2, 8)]

        if kind == "single":
            peaks = [rand_peak(0.05, *rng.uniform(55, 185, 2))]
        elif kind == "double":
            peaks = [rand_peak(0.05, *rng.uniform(55, 185, 2)), rand_peak(0.025, *rng.uniform(55, 185, 2))]
        elif kind == "diagonal":
            m = rng.uniform(70, 170)
            d = rng.uniform(0, 25)
            peaks = [rand_peak(0.05, m - d / 2, m + d / 2)]
        else:
            lo_edge = rng.uniform(25, 55)
            peaks = [rand_peak(0.08, lo_edge, rng.uniform(60, 195))]
        bg = [rng.uniform(0.0005, 0.004), rng.uniform(80, 160), rng.uniform(80, 160),
              rng.uniform(-0.004, 0.004), rng.uniform(-0.004, 0.004), rng.uniform(-0.2, 0.2), rng.uniform(-0.2, 0.2)]
        cells = background(X, Y, *bg) + sum(peak_pair(X, Y, *p) for p in peaks)
        cells = np.maximum(cells + rng.uniform(0.005, 0.03) * cells.max() * rng.standard_normal(N * N), 0.0)
        g = cells.reshape(N, N)
        g = 0.5 * (g + g.T)
        scores = [g[i, j] * (1.0 if i == j else 2.0) for i in range(N) for j in range(i, N)]
        total = sum(scores) / rng.uniform(0.3, 1.0)  # the 136 scores sum to D < 1
        scores = [float(f"{s / total:.6g}") for s in scores]
        truth = sorted([peaks[0][1], peaks[0][2]])
        events.append({"kind": kind, "truth": [round(t, 3) for t in truth], "scores": scores})
    return events


def as_f32(scores):
    return np.asarray(scores, dtype=np.float32).astype(np.float64)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bench", action="store_true", help="time the fits of the fixture's events")
    args = ap.parse_args()
    if args.bench:
        events = json.loads(FIXTURE.read_text())["events"]
        t0 = time.perf_counter()
        for e in events:
            fit_event(as_f32(e["scores"]))
        dt = time.perf_counter() - t0
        print(f"scipy: {len(events)} events in {dt:.2f} s = {len(events) / dt:.2f} fits/s")
        return
    events = generate()
    t0 = time.perf_counter()
    for e in events:
        e["scipy"] = fit_event(as_f32(e["scores"]))
    dt = time.perf_counter() - t0
    doc = {
        "description": "200 synthetic 136-score events and scipy curve_fit(method='trf') two-stage fits; "
                       "written by massfit/scripts/scipy_reference.py",
        "scipy_version": __import__("scipy").__version__,
        "events": events,
    }
    FIXTURE.parent.mkdir(parents=True, exist_ok=True)
    FIXTURE.write_text(json.dumps(doc, separators=(",", ":")) + "\n")
    print(f"wrote {FIXTURE} ({FIXTURE.stat().st_size} bytes); scipy {len(events) / dt:.2f} fits/s", file=sys.stderr)


if __name__ == "__main__":
    main()
