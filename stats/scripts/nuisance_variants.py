"""Cross-check of docs/STATISTICS.md: the kappa_lambda 95% CL intervals of the paper's yields
under nuisance treatments, with numpy/scipy only (independent of the Rust implementation).

Run: .venv/bin/python stats/scripts/nuisance_variants.py   (about 5 minutes; Nelder-Mead
profiles, so the 10-nuisance "per benchmark" row is indicative only)
"""
import numpy as np
from scipy.optimize import brentq, minimize, minimize_scalar

B0 = 32.654
GGF = [(1, 20.511), (0, 29.230), (5, 8.663)]
VBF = [(1, 1, 1, 0.118), (1, 2, 1, 39.847), (1, 1, 2, 0.067), (1, 1, 0, 0.485),
       (0.5, 1, 1, 24.376), (1.5, 1, 1, 81.080)]
SCHEMES = [("stat-only", 0, 0), ("optimistic", 0.10, 0.05), ("realistic", 0.20, 0.10),
           ("conservative", 0.30, 0.20)]


def vbf_basis(cv, c2v, kl):
    return [cv * cv * kl * kl, cv**4, c2v * c2v, cv**3 * kl, cv * c2v * kl, cv * cv * c2v]


# Morphing weights: yield(kl) = w_ggf(kl) . y_ggf + w_vbf(kl) . y_vbf.
M_GGF = np.linalg.inv([[1, k * k, k] for k, _ in GGF])
M_VBF = np.linalg.inv([vbf_basis(*v[:3]) for v in VBF])
Y_GGF = np.array([y for _, y in GGF])
Y_VBF = np.array([v[3] for v in VBF])


def weights(kl):
    return np.array([1, kl * kl, kl]) @ M_GGF, np.array(vbf_basis(1, 1, kl)) @ M_VBF


N_OBS = sum(w @ y for w, y in zip(weights(1.0), (Y_GGF, Y_VBF))) + B0


def deviance(mu):
    return 2 * (mu - N_OBS + N_OBS * np.log(N_OBS / mu)) if mu > 0 else np.inf


RESPONSES = {
    "lnN (1+r)^t": lambda r, t: (1 + r) ** t,
    "exp(r t)": lambda r, t: np.exp(r * t),
    "Gaussian 1+r t": lambda r, t: np.where(1 + r * t > 0, 1 + r * t, np.nan),
}


def mu_of(variant, resp, rs, rb, kl, t):
    """Expected count for nuisance vector t under a treatment; returns (mu, n_nuisances)."""
    wg, wv = weights(kl)
    g, v = wg @ Y_GGF, wv @ Y_VBF
    R = RESPONSES[resp]
    if variant == "independent":
        return (g + v) * R(rs, t[0]) + B0 * R(rb, t[1])
    if variant == "correlated":
        return (g + v) * R(rs, t[0]) + B0 * R(rb, t[0])
    if variant == "anti-correlated":
        return (g + v) * R(rs, t[0]) + B0 * R(rb, -t[0])
    if variant == "signal only":
        return (g + v) * R(rs, t[0]) + B0
    if variant == "swapped sizes":
        return (g + v) * R(rb, t[0]) + B0 * R(rs, t[1])
    if variant == "ggF only":
        return g * R(rs, t[0]) + v + B0 * R(rb, t[1])
    if variant == "per benchmark":
        return wg @ (Y_GGF * R(rs, t[:3])) + wv @ (Y_VBF * R(rs, t[3:9])) + B0 * R(rb, t[9])
    raise ValueError(variant)


DIMS = {"independent": 2, "correlated": 1, "anti-correlated": 1, "signal only": 1,
        "swapped sizes": 2, "ggF only": 2, "per benchmark": 10}


def q(variant, resp, rs, rb, kl):
    def obj(t):
        mu = mu_of(variant, resp, rs, rb, kl, t)
        return deviance(mu) + t @ t if np.isfinite(mu) else np.inf
    x0 = np.zeros(DIMS[variant])
    return minimize(obj, x0, method="Nelder-Mead",
                    options=dict(xatol=1e-10, fatol=1e-12, maxiter=40000, maxfev=40000)).fun


def intervals(f, lo=-5, hi=15, points=401, thr=3.84):
    ks = np.linspace(lo, hi, points)
    qs = np.array([f(k) for k in ks])
    i = int(qs.argmin())
    m = min(qs[i], minimize_scalar(f, bounds=(ks[max(i - 1, 0)], ks[min(i + 1, points - 1)]),
                                   method="bounded").fun)
    ends = [brentq(lambda k: f(k) - m - thr, ks[j], ks[j + 1], xtol=1e-8)
            for j in range(points - 1) if (qs[j] - m - thr) * (qs[j + 1] - m - thr) < 0]
    return [round(e, 3) for e in ends]


if __name__ == "__main__":
    for variant in DIMS:
        for resp in RESPONSES:
            if variant == "per benchmark" and resp != "lnN (1+r)^t":
                continue
            row = [intervals(lambda k: q(variant, resp, rs, rb, k), hi=25 if variant == "per benchmark" else 15)
                   for _, rs, rb in SCHEMES[1:]]
            print(f"{variant:16} {resp:15}", row, flush=True)
