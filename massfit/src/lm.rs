//! A small bounded Levenberg–Marquardt least-squares optimiser with an analytic Jacobian.
//!
//! Bounds are handled by projection with an active set: a parameter sitting on a bound whose
//! gradient pushes it outwards is frozen for that iteration, the damped normal equations are
//! solved for the others, and the trial point is clipped back into the box. A parameter with
//! equal bounds is therefore fixed, which is how the peak-exchange refit holds a shape.

use hh4b_simd::{self as simd, Kernel};
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// A least-squares problem: residuals r(p) and their Jacobian.
pub(crate) trait Residuals {
    /// Number of residuals.
    fn n_residuals(&self) -> usize;
    /// Number of parameters.
    fn n_params(&self) -> usize;
    /// Writes r(p) into `r` and, if given, ∂r/∂p into `jac` one parameter after another
    /// (column k, ∂r/∂p_k for every residual, at `k * n_residuals`): JᵀJ is then dot
    /// products of contiguous columns.
    fn eval(&self, p: &[f64], r: &mut [f64], jac: Option<&mut [f64]>);
}

/// Stopping rules of the optimiser (the defaults match scipy's `least_squares`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LmConfig {
    /// Most accepted-or-rejected steps before giving up. scipy's `least_squares` allows 100 n
    /// evaluations (1 700 for the primary fit's 17 parameters); at 200 steps 2.8 % of the
    /// main job's fits were still crawling along a flat valley, and 55 of those 5 818 went on
    /// to move by more than 1 GeV; at 600, 0.6–0.9 % reach the cap, for 2 % more time
    /// (BENCHMARKS.md, "The main job's first pass").
    pub max_iterations: usize,
    /// Stop when an accepted step lowers χ² by less than this fraction.
    pub ftol: f64,
    /// Stop when an accepted step moves every parameter by less than this relative amount.
    pub xtol: f64,
    /// Stop when the largest free gradient component falls below this (relative to χ²).
    pub gtol: f64,
    /// Stop when the last `stall_steps` accepted steps together lowered χ² by less than this
    /// fraction. In a flat valley (tails against widths) every step can still pass `ftol`
    /// while the centres move by thousandths of a GeV for a hundred steps. 0 disables.
    pub stall_ftol: f64,
    /// Accepted steps over which `stall_ftol` is measured.
    pub stall_steps: usize,
}

impl Default for LmConfig {
    fn default() -> Self {
        Self {
            max_iterations: 600,
            ftol: 1e-8,
            xtol: 1e-8,
            gtol: 1e-8,
            stall_ftol: 1e-5,
            stall_steps: 10,
        }
    }
}

/// Why the optimiser produced no result.
#[derive(Error, Debug, Clone, Copy, PartialEq)]
pub(crate) enum LmError {
    /// The residuals at the starting point are not finite.
    #[error("the residuals at the starting point are not finite")]
    NonFiniteStart,
}

/// The optimiser's answer.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct LmResult {
    /// Best parameters found.
    pub params: Vec<f64>,
    /// Σ r² at `params`.
    pub chi2: f64,
    /// Whether a stopping rule was met (rather than the iteration cap).
    pub converged: bool,
}

/// Minimises Σ r(p)² over the box [lower, upper] from `start` (clipped into the box).
pub(crate) fn minimize(
    problem: &impl Residuals,
    start: &[f64],
    lower: &[f64],
    upper: &[f64],
    cfg: &LmConfig,
) -> Result<LmResult, LmError> {
    let (m, n) = (problem.n_residuals(), problem.n_params());
    let clip = |p: &mut [f64]| {
        for k in 0..n {
            p[k] = p[k].clamp(lower[k], upper[k]);
        }
    };
    let mut p = start.to_vec();
    clip(&mut p);
    let mut r = vec![0.0; m];
    let mut jac = vec![0.0; m * n];
    problem.eval(&p, &mut r, Some(&mut jac));
    let mut chi2 = sum_sq(&r);
    if !chi2.is_finite() {
        return Err(LmError::NonFiniteStart);
    }

    let mut trial = vec![0.0; n];
    let mut r_trial = vec![0.0; m];
    let mut jac_trial = vec![0.0; m * n];
    let mut cholesky = vec![0.0; n * n];
    let mut normal = vec![0.0; n * n];
    let mut grad = vec![0.0; n];
    let mut free = Vec::with_capacity(n);
    let mut step = vec![0.0; n];
    let mut scale = vec![0.0f64; n];
    let mut lambda = 1e-3;
    // Nielsen's damping schedule: grow geometrically on rejections, shrink by the gain ratio.
    let mut nu = 2.0;
    let mut converged = false;
    let mut iterations = 0;
    let mut stall = StallWindow::new(cfg.stall_steps);

    'outer: while iterations < cfg.max_iterations {
        simd::run(NormalEquations {
            jac: &jac,
            r: &r,
            a: &mut normal,
            g: &mut grad,
        });
        free.clear();
        free.extend((0..n).filter(|&k| {
            let pinned_low = p[k] <= lower[k] && grad[k] > 0.0;
            let pinned_high = p[k] >= upper[k] && grad[k] < 0.0;
            lower[k] < upper[k] && !pinned_low && !pinned_high
        }));
        let g_max = free.iter().map(|&k| grad[k].abs()).fold(0.0, f64::max);
        if free.is_empty() || g_max <= cfg.gtol * chi2 || chi2 == 0.0 {
            converged = true;
            break;
        }
        // Marquardt's scaling by diag(JᵀJ) makes the damping indifferent to parameter units
        // (GeV, radians, amplitudes ~1e-2). As in MINPACK it is the running maximum, so a
        // column that fades (θ of a nearly round peak) keeps its damping instead of letting
        // the step along it blow up; the floor covers columns that were never non-zero.
        for k in 0..n {
            scale[k] = scale[k].max(normal[k * n + k]);
        }
        let diag_max = free.iter().map(|&k| scale[k]).fold(0.0, f64::max);
        let floor = 1e-12 * diag_max + f64::MIN_POSITIVE;
        loop {
            iterations += 1;
            if solve_damped(
                &normal,
                &scale,
                &grad,
                &free,
                (lambda, floor),
                &mut cholesky,
                &mut step,
            ) {
                trial.copy_from_slice(&p);
                for &k in &free {
                    trial[k] += step[k];
                }
                clip(&mut trial);
                // Most steps are accepted, so the Jacobian is computed with the residuals
                // (one pass over the cells) and kept if the step is.
                problem.eval(&trial, &mut r_trial, Some(&mut jac_trial));
                let chi2_trial = sum_sq(&r_trial);
                // Gain ratio of the step actually taken (after clipping) against the
                // Gauss–Newton model: Σ(r + Jδ)² = χ² + 2gᵀδ + δᵀAδ.
                for k in 0..n {
                    step[k] = trial[k] - p[k];
                }
                let predicted = -(2.0 * dot(&grad, &step) + quad(&normal, &step, n));
                let actual = chi2 - chi2_trial;
                let rho = if predicted > 0.0 {
                    actual / predicted
                } else {
                    -1.0
                };
                if actual > 0.0 && chi2_trial.is_finite() {
                    // scipy's rules: a small gain counts only when the model was trustworthy.
                    let small_gain = actual <= cfg.ftol * chi2 && rho > 0.25;
                    let small_step =
                        dot(&step, &step).sqrt() <= cfg.xtol * (cfg.xtol + dot(&p, &p).sqrt());
                    std::mem::swap(&mut p, &mut trial);
                    std::mem::swap(&mut r, &mut r_trial);
                    std::mem::swap(&mut jac, &mut jac_trial);
                    chi2 = chi2_trial;
                    let shrink = 1.0 - (2.0 * rho.clamp(0.0, 1.0) - 1.0).powi(3);
                    lambda = (lambda * shrink.max(1.0 / 3.0)).max(1e-12);
                    nu = 2.0;
                    let stalled = stall.push(chi2) < cfg.stall_ftol * chi2;
                    if small_gain || small_step || stalled {
                        converged = true;
                        break 'outer;
                    }
                    break;
                }
            }
            lambda *= nu;
            nu *= 2.0;
            // No downhill step even with heavy damping: p is a (bounded) minimum.
            if lambda > 1e12 {
                converged = true;
                break 'outer;
            }
            if iterations >= cfg.max_iterations {
                break 'outer;
            }
        }
    }
    Ok(LmResult {
        params: p,
        chi2,
        converged,
    })
}

/// χ² after each of the last `steps` accepted steps, for the stall rule.
struct StallWindow {
    history: Vec<f64>,
    next: usize,
}

impl StallWindow {
    fn new(steps: usize) -> Self {
        Self {
            history: vec![f64::INFINITY; steps],
            next: 0,
        }
    }

    /// Records an accepted step's χ²; returns the decrease over the window (infinite until
    /// the window has filled, and always without a window).
    fn push(&mut self, chi2: f64) -> f64 {
        let Some(oldest) = self.history.get_mut(self.next) else {
            return f64::INFINITY;
        };
        let decrease = *oldest - chi2;
        *oldest = chi2;
        self.next = (self.next + 1) % self.history.len();
        decrease
    }
}

fn sum_sq(r: &[f64]) -> f64 {
    dot(r, r)
}

/// a · b with eight partial sums, which the compiler keeps in vector registers (a single
/// running sum is a chain of dependent additions it may not reorder). The order of the sums
/// is fixed, so every vector width gives the same bits.
#[inline(always)]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    const LANES: usize = 8;
    let (ca, cb) = (a.chunks_exact(LANES), b.chunks_exact(LANES));
    let tail: f64 = ca
        .remainder()
        .iter()
        .zip(cb.remainder())
        .map(|(x, y)| x * y)
        .sum();
    let mut acc = [0.0; LANES];
    for (x, y) in ca.zip(cb) {
        for lane in 0..LANES {
            acc[lane] += x[lane] * y[lane];
        }
    }
    acc.iter().sum::<f64>() + tail
}

/// δᵀAδ for the symmetric n × n matrix `a`.
fn quad(a: &[f64], d: &[f64], n: usize) -> f64 {
    (0..n).map(|k| d[k] * dot(&a[k * n..(k + 1) * n], d)).sum()
}

/// JᵀJ (into `a`, n × n) and the half-gradient Jᵀr (into `g`) from the parameter-major
/// Jacobian of m residuals and n parameters.
struct NormalEquations<'a> {
    jac: &'a [f64],
    r: &'a [f64],
    a: &'a mut [f64],
    g: &'a mut [f64],
}

impl Kernel for NormalEquations<'_> {
    type Output = ();

    #[inline(always)]
    fn run(self) {
        let (m, n) = (self.r.len(), self.g.len());
        let column = |k: usize| &self.jac[k * m..(k + 1) * m];
        for k in 0..n {
            self.g[k] = dot(column(k), self.r);
            for l in k..n {
                let v = dot(column(k), column(l));
                self.a[k * n + l] = v;
                self.a[l * n + k] = v;
            }
        }
    }
}

/// Solves (A_ff + λ D_ff) s_f = −g_f on the free parameters by Cholesky (into the scratch
/// `l`), D = max(scale, floor); `false` when the damped matrix is not positive definite (the
/// caller damps harder).
fn solve_damped(
    a: &[f64],
    scale: &[f64],
    g: &[f64],
    free: &[usize],
    (lambda, floor): (f64, f64),
    l: &mut [f64],
    step: &mut [f64],
) -> bool {
    let n = g.len();
    let f = free.len();
    for (r, &kr) in free.iter().enumerate() {
        for (c, &kc) in free.iter().enumerate().take(r + 1) {
            let mut v = a[kr * n + kc];
            if r == c {
                v += lambda * scale[kr].max(floor);
            }
            for s in 0..c {
                v -= l[r * f + s] * l[c * f + s];
            }
            if r == c {
                if !(v > 0.0 && v.is_finite()) {
                    return false;
                }
                l[r * f + r] = v.sqrt();
            } else {
                l[r * f + c] = v / l[c * f + c];
            }
        }
    }
    // Forward then backward substitution; the solution goes back to full-length indices.
    let mut y = vec![0.0; f];
    for r in 0..f {
        let s: f64 = (0..r).map(|c| l[r * f + c] * y[c]).sum();
        y[r] = (-g[free[r]] - s) / l[r * f + r];
    }
    for r in (0..f).rev() {
        let s: f64 = (r + 1..f).map(|c| l[c * f + r] * y[c]).sum();
        y[r] = (y[r] - s) / l[r * f + r];
    }
    step.fill(0.0);
    for (r, &k) in free.iter().enumerate() {
        step[k] = y[r];
    }
    step.iter().all(|s| s.is_finite())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// r_k = a · exp(−b t_k) − y_k, a classic small test.
    struct Exp {
        t: Vec<f64>,
        y: Vec<f64>,
    }

    impl Residuals for Exp {
        fn n_residuals(&self) -> usize {
            self.t.len()
        }
        fn n_params(&self) -> usize {
            2
        }
        fn eval(&self, p: &[f64], r: &mut [f64], jac: Option<&mut [f64]>) {
            for (k, &t) in self.t.iter().enumerate() {
                r[k] = p[0] * (-p[1] * t).exp() - self.y[k];
            }
            if let Some(j) = jac {
                let m = self.t.len();
                for (k, &t) in self.t.iter().enumerate() {
                    j[k] = (-p[1] * t).exp();
                    j[m + k] = -p[0] * t * (-p[1] * t).exp();
                }
            }
        }
    }

    fn problem() -> Exp {
        let t: Vec<f64> = (0..20).map(|k| k as f64 * 0.25).collect();
        let y = t.iter().map(|t| 3.0 * (-0.7 * t).exp()).collect();
        Exp { t, y }
    }

    #[test]
    fn normal_equations_give_the_same_bits_on_every_instruction_set() {
        let (m, n) = (37, 5);
        let jac: Vec<f64> = (0..m * n).map(|k| (k as f64 * 0.37).sin()).collect();
        let r: Vec<f64> = (0..m).map(|k| (k as f64 * 1.3).cos()).collect();
        let solve = |isa| {
            let (mut a, mut g) = (vec![0.0; n * n], vec![0.0; n]);
            let kernel = NormalEquations {
                jac: &jac,
                r: &r,
                a: &mut a,
                g: &mut g,
            };
            simd::run_on(isa, kernel);
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            (bits(&a), bits(&g))
        };
        let (a, g) = simd::same_on_every_isa(solve);
        let floats = |v: Vec<u64>| v.into_iter().map(f64::from_bits).collect::<Vec<_>>();
        let (a, g) = (floats(a), floats(g));
        let column = |k: usize| &jac[k * m..(k + 1) * m];
        let plain = |x: &[f64], y: &[f64]| x.iter().zip(y).map(|(x, y)| x * y).sum::<f64>();
        assert!((g[2] - plain(column(2), &r)).abs() < 1e-12);
        assert!((a[n + 3] - plain(column(1), column(3))).abs() < 1e-12);
    }

    #[test]
    fn finds_the_unconstrained_minimum() {
        let inf = f64::INFINITY;
        let res = minimize(
            &problem(),
            &[1.0, 0.1],
            &[-inf; 2],
            &[inf; 2],
            &LmConfig::default(),
        )
        .unwrap();
        assert!(res.converged);
        assert!((res.params[0] - 3.0).abs() < 1e-6 && (res.params[1] - 0.7).abs() < 1e-6);
    }

    #[test]
    fn respects_bounds_and_fixed_parameters() {
        let cfg = LmConfig::default();
        let res = minimize(&problem(), &[1.0, 0.1], &[0.0, 0.0], &[2.0, 5.0], &cfg).unwrap();
        assert_eq!(res.params[0], 2.0);
        assert!(res.params[1] > 0.0 && res.params[1] < 0.7);
        let fixed = minimize(&problem(), &[1.0, 0.5], &[0.0, 0.5], &[9.0, 0.5], &cfg).unwrap();
        assert_eq!(fixed.params[1], 0.5);
    }
}
