//! Garwood (exact, central) Poisson confidence intervals, also for the non-integer effective
//! event counts of weighted samples.
//!
//! For n observed events the central interval at confidence `cl` (α = 1 − cl) is
//! [Γ⁻¹(α/2; n), Γ⁻¹(1 − α/2; n + 1)], the quantiles of unit-scale gamma distributions
//! (equivalently ½χ²(2n) and ½χ²(2n+2)); the lower end is 0 at n = 0. The regularised
//! incomplete gamma function is computed as in Numerical Recipes (series below x = a + 1, a
//! continued fraction above) and inverted by bisection, which is slow but cannot fail.

use crate::error::{Result, StatsError, non_negative};

/// The confidence level of a ±1σ Gaussian interval, erf(1/√2): the "68%" of error bands.
pub const ONE_SIGMA_CL: f64 = 0.682_689_492_137_085_9;

/// Relative accuracy of the series, the continued fraction and the quantiles.
const EPSILON: f64 = 1e-15;
/// Iterations of the series or continued fraction before accepting the current value.
const MAX_TERMS: usize = 1000;

/// The central Poisson interval [low, high] on the mean for `n` ≥ 0 observed (possibly
/// effective, non-integer) events at confidence `cl` in (0, 1).
pub fn garwood_interval(n: f64, cl: f64) -> Result<(f64, f64)> {
    let n = non_negative("event count", n)?;
    if !(cl > 0.0 && cl < 1.0) {
        return Err(StatsError::InvalidInput {
            name: "confidence level",
            value: cl,
            reason: "must be in (0, 1)",
        });
    }
    let tail = 0.5 * (1.0 - cl);
    let low = if n > 0.0 {
        gamma_quantile(n, tail)
    } else {
        0.0
    };
    Ok((low, gamma_quantile(n + 1.0, 1.0 - tail)))
}

/// x with P(a, x) = p, for a > 0 and p in (0, 1), by bracketing and bisection.
fn gamma_quantile(a: f64, p: f64) -> f64 {
    let mut high = a + 10.0 * a.sqrt() + 10.0;
    while regularized_gamma_p(a, high) < p {
        high *= 2.0;
    }
    let mut low = 0.0;
    while high - low > EPSILON * high {
        let mid = 0.5 * (low + high);
        if regularized_gamma_p(a, mid) < p {
            low = mid;
        } else {
            high = mid;
        }
    }
    0.5 * (low + high)
}

/// The regularised lower incomplete gamma function P(a, x) for a > 0, x ≥ 0.
fn regularized_gamma_p(a: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    let log_prefactor = a * x.ln() - x - ln_gamma(a);
    if x < a + 1.0 {
        // P = e^{−x} x^a / Γ(a) Σ_k x^k / (a (a+1) ... (a+k)).
        let mut term = 1.0 / a;
        let mut sum = term;
        for k in 1..MAX_TERMS {
            term *= x / (a + k as f64);
            sum += term;
            if term.abs() < sum.abs() * EPSILON {
                break;
            }
        }
        (sum * log_prefactor.exp()).min(1.0)
    } else {
        // Q = 1 − P by its continued fraction, evaluated with the modified Lentz method.
        let tiny = 1e-300;
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / tiny;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..MAX_TERMS {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            d = if d.abs() < tiny { 1.0 / tiny } else { 1.0 / d };
            c = b + an / c;
            if c.abs() < tiny {
                c = tiny;
            }
            let delta = d * c;
            h *= delta;
            if (delta - 1.0).abs() < EPSILON {
                break;
            }
        }
        (1.0 - log_prefactor.exp() * h).max(0.0)
    }
}

/// ln Γ(x) for x > 0 by the Lanczos approximation (g = 7, 9 terms; ~1e-15 relative).
fn ln_gamma(x: f64) -> f64 {
    const G: f64 = 7.0;
    const COEFFICIENTS: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        // Reflection, Γ(x)Γ(1−x) = π / sin(πx), keeps the series in its accurate range.
        let pi = std::f64::consts::PI;
        return (pi / (pi * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let t = x + G + 0.5;
    let series = COEFFICIENTS[1..]
        .iter()
        .enumerate()
        .fold(COEFFICIENTS[0], |acc, (i, c)| {
            acc + c / (x + i as f64 + 1.0)
        });
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + series.ln()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn incomplete_gamma_matches_scipy() {
        for (a, x, want) in [
            (2.5, 1.7, 0.361_430_076_896_204_93),
            (0.5, 0.01, 0.112_462_916_018_284_91),
            (30.0, 25.0, 0.182_103_915_977_455_1),
        ] {
            let got = regularized_gamma_p(a, x);
            assert!(
                (got - want).abs() < 1e-13,
                "P({a}, {x}) = {got}, want {want}"
            );
        }
        assert!((ln_gamma(5.0) - 24f64.ln()).abs() < 1e-13);
        assert!((ln_gamma(0.5) - std::f64::consts::PI.sqrt().ln()).abs() < 1e-13);
    }

    #[test]
    fn garwood_matches_scipy_chi2_quantiles() {
        for (n, low, high) in [
            (0.0, 0.0, 1.841_021_645_009_263_4),
            (1.0, 0.172_753_779_023_449_96, 3.299_526_559_115_855),
            (5.0, 2.840_308_855_593_220_5, 8.382_472_652_146_888),
            (20.5, 16.009_527_282_316_9, 26.101_171_261_594_3),
            (100.0, 90.016_745_177_113_4, 111.033_360_941_149_67),
        ] {
            let (l, h) = garwood_interval(n, ONE_SIGMA_CL).unwrap();
            assert!(
                (l - low).abs() < 1e-9 * (1.0 + low),
                "n = {n}: low {l} vs {low}"
            );
            assert!(
                (h - high).abs() < 1e-9 * high,
                "n = {n}: high {h} vs {high}"
            );
        }
    }

    #[test]
    fn bad_inputs_are_errors() {
        assert!(garwood_interval(-1.0, 0.68).is_err());
        assert!(garwood_interval(f64::NAN, 0.68).is_err());
        assert!(garwood_interval(1.0, 1.0).is_err());
        assert!(garwood_interval(1.0, 0.0).is_err());
    }
}
