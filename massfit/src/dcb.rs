//! The one-dimensional double-sided crystal ball (DCB): a unit Gaussian core with power-law
//! tails on both sides, continuous with a continuous first derivative.

use crate::exp_ln::{exp, ln};
use serde::{Deserialize, Serialize};

/// Tail parameters of the DCB: the tails start `alpha` core widths from the mean and fall
/// as a power law of order `n`. The paper shares them between the two rotated axes.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Tails {
    /// Start of the low tail, in units of σ.
    pub alpha_lo: f64,
    /// Power of the low tail.
    pub n_lo: f64,
    /// Start of the high tail, in units of σ.
    pub alpha_hi: f64,
    /// Power of the high tail.
    pub n_hi: f64,
}

/// The DCB at the standardised coordinate t = (x − μ)/σ, with its peak value 1 at t = 0 (not
/// normalised: a caller that needs a density integrates it over its region).
pub fn double_sided_crystal_ball(t: f64, tails: &Tails) -> f64 {
    exp(log_dcb(t, tails).value)
}

/// Logarithm of the DCB at a point and its partial derivatives, for the analytic Jacobian.
///
/// Logs, because a 2D term is a product of two DCBs: the sum of two logs needs one `exp`
/// instead of two, and every partial of the product is the product times a log-partial.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct LogDcb {
    pub value: f64,
    pub d_t: f64,
    pub d_alpha_lo: f64,
    pub d_n_lo: f64,
    pub d_alpha_hi: f64,
    pub d_n_hi: f64,
}

/// ln DCB at the standardised coordinate t = (x − μ)/σ; the peak value is 1 (log 0).
///
/// Without branches: both sides are computed and the right one selected, so a loop over
/// cells vectorises (the core and either tail sit side by side in one vector).
#[inline(always)]
pub(crate) fn log_dcb(t: f64, tails: &Tails) -> LogDcb {
    let low = t < -tails.alpha_lo;
    let high = t > tails.alpha_hi;
    // The tail on t's side, at distance w = |t| from the mean (in σ): −α²/2 − n ln z with
    // z = 1 + α (w − α)/n, which matches the Gaussian's value and slope at w = α.
    let (sign, alpha, n) = if low {
        (-1.0, tails.alpha_lo, tails.n_lo)
    } else {
        (1.0, tails.alpha_hi, tails.n_hi)
    };
    let w = sign * t;
    let z = if low || high {
        1.0 + alpha * (w - alpha) / n
    } else {
        1.0
    };
    let ln_z = ln(z);
    let inv_z = 1.0 / z;
    let tail_value = -0.5 * alpha * alpha - n * ln_z;
    // ∂/∂α and ∂/∂n of the tail, on the side it is on.
    let d_alpha = -alpha - (w - 2.0 * alpha) * inv_z;
    let d_n = -ln_z + (z - 1.0) * inv_z;
    let core = !(low || high);
    LogDcb {
        value: if core { -0.5 * t * t } else { tail_value },
        d_t: if core { -t } else { -sign * alpha * inv_z },
        d_alpha_lo: if low { d_alpha } else { 0.0 },
        d_n_lo: if low { d_n } else { 0.0 },
        d_alpha_hi: if high { d_alpha } else { 0.0 },
        d_n_hi: if high { d_n } else { 0.0 },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TAILS: Tails = Tails {
        alpha_lo: 1.2,
        n_lo: 2.5,
        alpha_hi: 0.8,
        n_hi: 6.0,
    };

    #[test]
    fn continuous_at_the_joins() {
        for t0 in [-TAILS.alpha_lo, TAILS.alpha_hi] {
            let a = log_dcb(t0 - 1e-9, &TAILS);
            let b = log_dcb(t0 + 1e-9, &TAILS);
            assert!((a.value - b.value).abs() < 1e-8);
            assert!((a.d_t - b.d_t).abs() < 1e-7);
        }
        assert_eq!(log_dcb(0.0, &TAILS).value, 0.0);
        // Power-law tail: f ∝ (B − t)^(−n) far out.
        let far = log_dcb(-50.0, &TAILS).value - log_dcb(-100.0, &TAILS).value;
        assert!(far > 0.0);
    }

    #[test]
    fn gradient_matches_finite_differences() {
        let h = 1e-6;
        for t in [-4.0, -1.0, 0.3, 2.5, 7.0] {
            let e = log_dcb(t, &TAILS);
            let num_t = (log_dcb(t + h, &TAILS).value - log_dcb(t - h, &TAILS).value) / (2.0 * h);
            assert!((e.d_t - num_t).abs() < 1e-6, "t = {t}");
            let shifted = |f: fn(&mut Tails)| {
                let mut up = TAILS;
                f(&mut up);
                (log_dcb(t, &up).value - e.value) / h
            };
            assert!((e.d_alpha_lo - shifted(|p| p.alpha_lo += 1e-6)).abs() < 1e-4);
            assert!((e.d_n_lo - shifted(|p| p.n_lo += 1e-6)).abs() < 1e-4);
            assert!((e.d_alpha_hi - shifted(|p| p.alpha_hi += 1e-6)).abs() < 1e-4);
            assert!((e.d_n_hi - shifted(|p| p.n_hi += 1e-6)).abs() < 1e-4);
        }
    }
}
