//! The unbinned extended maximum-likelihood fit of two yields with fixed shapes.
//!
//! −ln L(ν_s, ν_b) = ν_s + ν_b − Σ_i ln(ν_s f_s(x_i) + ν_b f_b(x_i)), with f_s and f_b the
//! shapes normalised over the fit region. It is convex in (ν_s, ν_b), and its gradient and
//! Hessian are analytic, so the damped Newton of [`crate::minimise`] finds the minimum in a
//! few steps. Yields may come out negative (as RooFit's do) as long as the total density stays
//! positive at every event: clipping them at zero would bias the spread the study measures.

use crate::minimise::minimise;

/// The fitted yields with their uncertainties from the inverse Hessian.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct YieldFit {
    /// Fitted signal (ZZ) yield in the fit region.
    pub signal: f64,
    /// Fitted background (QCD) yield in the fit region.
    pub background: f64,
    /// Uncertainty of the signal yield.
    pub signal_error: f64,
    /// Uncertainty of the background yield.
    pub background_error: f64,
}

/// Fits the two yields to events whose normalised shape values are `f_signal[i]` and
/// `f_background[i]`; `start` is the starting (ν_s, ν_b). `None` when there are no events or
/// the minimiser does not converge.
pub fn fit_yields(f_signal: &[f64], f_background: &[f64], start: [f64; 2]) -> Option<YieldFit> {
    if f_signal.is_empty() || f_signal.len() != f_background.len() {
        return None;
    }
    let objective = |nu: &[f64; 2]| {
        let (mut value, mut grad, mut hess) = (nu[0] + nu[1], [1.0, 1.0], [[0.0; 2]; 2]);
        for (&s, &b) in f_signal.iter().zip(f_background) {
            let total = nu[0] * s + nu[1] * b;
            if !(total > 0.0) {
                return None;
            }
            value -= total.ln();
            grad[0] -= s / total;
            grad[1] -= b / total;
            let t2 = total * total;
            hess[0][0] += s * s / t2;
            hess[0][1] += s * b / t2;
            hess[1][1] += b * b / t2;
        }
        hess[1][0] = hess[0][1];
        Some((value, grad, hess))
    };
    let (nu, _) = minimise(objective, start)?;
    let (_, _, h) = objective(&nu)?;
    let det = h[0][0] * h[1][1] - h[0][1] * h[1][0];
    if !(det > 0.0) {
        return None;
    }
    Some(YieldFit {
        signal: nu[0],
        background: nu[1],
        signal_error: (h[1][1] / det).sqrt(),
        background_error: (h[0][0] / det).sqrt(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_separated_components_are_counted() {
        // Events where only one shape is non-zero: the fit counts each kind.
        let f_s = [1.0, 1.0, 1.0, 0.0, 0.0];
        let f_b = [0.0, 0.0, 0.0, 1.0, 1.0];
        let fit = fit_yields(&f_s, &f_b, [1.0, 1.0]).unwrap();
        assert!((fit.signal - 3.0).abs() < 1e-9, "{fit:?}");
        assert!((fit.background - 2.0).abs() < 1e-9, "{fit:?}");
        // Poisson: σ = √N.
        assert!((fit.signal_error - 3f64.sqrt()).abs() < 1e-9, "{fit:?}");
    }

    #[test]
    fn no_events_or_mismatched_lengths_give_none() {
        assert!(fit_yields(&[], &[], [1.0, 1.0]).is_none());
        assert!(fit_yields(&[1.0], &[1.0, 2.0], [1.0, 1.0]).is_none());
    }
}
