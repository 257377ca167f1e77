//! Asimov discovery significance Z_A of a counting experiment with an uncertain background
//! (Cowan, Cranmer, Gross, Vitells, arXiv:1007.1727, eq. 20; the paper's appendix
//! "Sensitivity estimation").
//!
//! The paper writes
//! Z_A = √(2{(s+b) ln[(s+b)(b+σ_b²)/(b²+(s+b)σ_b²)] − (b²/σ_b²) ln[1 + σ_b² s/(b(b+σ_b²))]}).
//! Evaluated as written it cancels catastrophically for s ≪ b and divides by zero at σ_b = 0.
//! With x = s/b and u = σ_b²/(b+σ_b²) it is exactly Z_A² = 2b [g(x) − g(ux)/u], where
//! g(y) = (1+y) ln(1+y) − y, and that form is stable: g is summed as a series for small y,
//! and u = 0 (σ_b = 0) is the plain Asimov formula Z_A² = 2b g(x) = 2((s+b) ln(1+s/b) − s).

use crate::error::{Result, non_negative, positive};

/// Below this y, g(y) is summed as a series (the closed form would cancel to y² ≪ y).
const SERIES_LIMIT: f64 = 1e-2;

/// Z_A for `s` expected signal and `b` expected background events with absolute background
/// uncertainty `sigma_b` (σ_b = 0: no systematic uncertainty).
///
/// Errors, never NaN: `s` and `b` must be finite and > 0, `sigma_b` finite and ≥ 0.
pub fn asimov_significance(s: f64, b: f64, sigma_b: f64) -> Result<f64> {
    let s = positive("signal yield s", s)?;
    let b = positive("background yield b", b)?;
    let sigma_b = non_negative("background uncertainty sigma_b", sigma_b)?;
    let x = s / b;
    let var = sigma_b * sigma_b;
    let reduced = if var == 0.0 {
        g(x)
    } else {
        let u = var / (b + var);
        g(x) - g(u * x) / u
    };
    // Exact arithmetic gives reduced > 0 for s > 0; rounding can leave a tiny negative
    // value when σ_b ≫ b (Z_A → 0), which must not turn into NaN under the root.
    Ok((2.0 * b * reduced.max(0.0)).sqrt())
}

/// Z_A with the background uncertainty given relative to the background, σ_b = `rel_unc_b` × b,
/// the way the paper quotes its uncertainty schemes.
pub fn asimov_significance_rel(s: f64, b: f64, rel_unc_b: f64) -> Result<f64> {
    let rel = non_negative("relative background uncertainty", rel_unc_b)?;
    asimov_significance(s, b, rel * b)
}

/// g(y) = (1+y) ln(1+y) − y for y ≥ 0, accurate to rounding also for tiny y.
fn g(y: f64) -> f64 {
    if y < SERIES_LIMIT {
        // g(y) = Σ_{k≥2} (−1)^k y^k / (k(k−1)); eight terms reach 1e-16 relative at the limit.
        let mut term = y;
        let mut sum = 0.0;
        for k in 2..10 {
            term *= -y;
            let kf = k as f64;
            sum -= term / (kf * (kf - 1.0));
        }
        sum
    } else {
        (1.0 + y) * y.ln_1p() - y
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The paper's formula evaluated literally, for moderate values where it is accurate.
    fn literal(s: f64, b: f64, sb: f64) -> f64 {
        let v = sb * sb;
        let t1 = (s + b) * ((s + b) * (b + v) / (b * b + (s + b) * v)).ln();
        let t2 = b * b / v * (1.0 + v * s / (b * (b + v))).ln();
        (2.0 * (t1 - t2)).sqrt()
    }

    #[test]
    fn matches_hand_computed_values() {
        // Values from numpy with the literal formulas.
        let cases = [
            (10.0, 100.0, 0.0, 0.983_991_644_756_948_4),
            (5.0, 10.0, 2.0, 1.217_144_951_631_942_6),
            (20.511, 32.654, 0.0, 3.287_361_093_291_068),
            (20.511, 32.654, 3.2654, 2.790_556_938_516_659_5),
        ];
        for (s, b, sb, want) in cases {
            let got = asimov_significance(s, b, sb).unwrap();
            assert!(
                (got - want).abs() < 1e-12,
                "Z_A({s}, {b}, {sb}) = {got}, want {want}"
            );
        }
    }

    #[test]
    fn stable_form_equals_literal_formula() {
        for (s, b, sb) in [(1.0, 3.0, 0.5), (50.0, 20.0, 8.0), (3.0, 1000.0, 30.0)] {
            let got = asimov_significance(s, b, sb).unwrap();
            assert!((got - literal(s, b, sb)).abs() < 1e-9);
        }
    }

    #[test]
    fn small_signal_limit_is_s_over_sqrt_b_plus_var() {
        // For s ≪ b, Z_A → s/√(b + σ_b²); the literal formula loses 5% here to cancellation.
        let (s, b, sb): (f64, f64, f64) = (1e-3, 1e4, 50.0);
        let want = s / (b + sb * sb).sqrt();
        let got = asimov_significance(s, b, sb).unwrap();
        assert!((got / want - 1.0).abs() < 1e-6, "{got} vs {want}");
    }

    #[test]
    fn continuous_at_zero_background_uncertainty() {
        let z0 = asimov_significance(20.0, 30.0, 0.0).unwrap();
        let z_eps = asimov_significance(20.0, 30.0, 1e-7).unwrap();
        assert!((z0 - z_eps).abs() < 1e-10);
        assert!(z0 > asimov_significance(20.0, 30.0, 1.0).unwrap());
    }

    #[test]
    fn huge_background_uncertainty_gives_small_finite_value() {
        let z = asimov_significance(1.0, 10.0, 1e9).unwrap();
        assert!(z.is_finite() && (0.0..1e-6).contains(&z));
    }

    #[test]
    fn bad_inputs_are_errors() {
        for (s, b, sb) in [
            (0.0, 10.0, 0.0),
            (1.0, 0.0, 0.0),
            (-1.0, 10.0, 0.0),
            (1.0, -10.0, 0.0),
            (1.0, 10.0, -0.1),
            (f64::NAN, 10.0, 0.0),
            (1.0, f64::INFINITY, 0.0),
            (1.0, 10.0, f64::NAN),
        ] {
            assert!(asimov_significance(s, b, sb).is_err(), "({s}, {b}, {sb})");
        }
        assert!(asimov_significance_rel(1.0, 10.0, -0.1).is_err());
    }

    #[test]
    fn relative_uncertainty_scales_with_background() {
        let a = asimov_significance_rel(20.0, 40.0, 0.1).unwrap();
        let b = asimov_significance(20.0, 40.0, 4.0).unwrap();
        assert_eq!(a, b);
    }
}
