//! Signal yield as a function of the Higgs couplings, morphed from benchmark samples
//! (appendix "Signal process modeling" of the paper).
//!
//! ggF: σ(κλ, κt) = A_box κt⁴ + A_tri κt² κλ² + A_int κt³ κλ.
//! VBF: the amplitude is a sum of three diagrams, A = C_V² a + C_V κλ b + C_2V c (t-channel
//! VV→HH with two VVH vertices, s-channel through the trilinear vertex, VVHH contact), so
//! |A|² has six terms: C_V⁴, C_V² κλ², C_2V², C_V³ κλ, C_V² C_2V, C_V C_2V κλ.
//! The coefficients follow from benchmark yields by solving a 3×3 or 6×6 linear system, so any
//! non-degenerate choice of benchmarks works, not only the paper's.

use crate::error::{Result, StatsError};
use crate::linalg::solve;
use crate::yields::{GgfBenchmark, VbfBenchmark, YieldTable};

/// A point in coupling space (κλ, κt, C_V, C_2V).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Couplings {
    /// Trilinear Higgs self-coupling modifier κλ.
    pub kl: f64,
    /// Top Yukawa modifier κt.
    pub kt: f64,
    /// HVV coupling modifier C_V.
    pub cv: f64,
    /// HHVV coupling modifier C_2V.
    pub c2v: f64,
}

impl Couplings {
    /// The Standard Model with κλ = `kl`: what the κλ scan varies.
    pub fn sm_with_kl(kl: f64) -> Self {
        Couplings {
            kl,
            kt: 1.0,
            cv: 1.0,
            c2v: 1.0,
        }
    }
}

/// The ggF 3-term parameterisation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GgfModel {
    /// Coefficients of [κt⁴, κt² κλ², κt³ κλ]: A_box, A_tri, A_int.
    pub coefficients: [f64; 3],
}

impl GgfModel {
    /// Solves for the coefficients from exactly three benchmarks; errors if they are degenerate.
    pub fn from_benchmarks(points: &[GgfBenchmark]) -> Result<Self> {
        let points: &[GgfBenchmark; 3] =
            points.try_into().map_err(|_| StatsError::BenchmarkCount {
                process: "ggF",
                expected: 3,
                got: points.len(),
            })?;
        let matrix = points.map(|p| Self::basis(p.kl, p.kt));
        let coefficients = solve(matrix, points.map(|p| p.events))
            .ok_or(StatsError::Singular { process: "ggF" })?;
        Ok(GgfModel { coefficients })
    }

    /// The yield at (κλ, κt).
    pub fn yield_at(&self, kl: f64, kt: f64) -> f64 {
        dot(&self.coefficients, &Self::basis(kl, kt))
    }

    /// The three coupling monomials multiplying A_box, A_tri, A_int.
    fn basis(kl: f64, kt: f64) -> [f64; 3] {
        let kt2 = kt * kt;
        [kt2 * kt2, kt2 * kl * kl, kt2 * kt * kl]
    }
}

/// The VBF 6-term parameterisation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VbfModel {
    /// Coefficients of [C_V² κλ², C_V⁴, C_2V², C_V³ κλ, C_V C_2V κλ, C_V² C_2V].
    pub coefficients: [f64; 6],
}

impl VbfModel {
    /// Solves for the coefficients from exactly six benchmarks; errors if they are degenerate.
    pub fn from_benchmarks(points: &[VbfBenchmark]) -> Result<Self> {
        let points: &[VbfBenchmark; 6] =
            points.try_into().map_err(|_| StatsError::BenchmarkCount {
                process: "VBF",
                expected: 6,
                got: points.len(),
            })?;
        let matrix = points.map(|p| Self::basis(p.cv, p.c2v, p.kl));
        let coefficients = solve(matrix, points.map(|p| p.events))
            .ok_or(StatsError::Singular { process: "VBF" })?;
        Ok(VbfModel { coefficients })
    }

    /// The yield at (C_V, C_2V, κλ).
    pub fn yield_at(&self, cv: f64, c2v: f64, kl: f64) -> f64 {
        dot(&self.coefficients, &Self::basis(cv, c2v, kl))
    }

    /// The six coupling monomials of |A|², in the order of `coefficients`.
    fn basis(cv: f64, c2v: f64, kl: f64) -> [f64; 6] {
        let cv2 = cv * cv;
        [
            cv2 * kl * kl,
            cv2 * cv2,
            c2v * c2v,
            cv2 * cv * kl,
            cv * c2v * kl,
            cv2 * c2v,
        ]
    }
}

/// Total HH signal yield: ggF plus, when the yields file has VBF benchmarks, VBF.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SignalModel {
    /// The ggF parameterisation.
    pub ggf: GgfModel,
    /// The VBF parameterisation; `None` when the file lists no VBF benchmarks.
    pub vbf: Option<VbfModel>,
}

impl SignalModel {
    /// Builds both parameterisations from a yields file.
    pub fn from_table(table: &YieldTable) -> Result<Self> {
        let ggf = GgfModel::from_benchmarks(&table.ggf)?;
        let vbf = if table.vbf.is_empty() {
            None
        } else {
            Some(VbfModel::from_benchmarks(&table.vbf)?)
        };
        Ok(SignalModel { ggf, vbf })
    }

    /// The expected signal yield at `c`. It can be negative far from the benchmarks if the
    /// benchmark yields are inconsistent; the likelihood rejects such points.
    pub fn yield_at(&self, c: &Couplings) -> f64 {
        let vbf = self.vbf.map_or(0.0, |v| v.yield_at(c.cv, c.c2v, c.kl));
        self.ggf.yield_at(c.kl, c.kt) + vbf
    }
}

/// Σ a_i b_i.
fn dot<const N: usize>(a: &[f64; N], b: &[f64; N]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper() -> YieldTable {
        YieldTable::from_toml_str(crate::PAPER_YIELDS, "paper").unwrap()
    }

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-9 * (1.0 + b.abs())
    }

    #[test]
    fn ggf_coefficients_match_hand_solution() {
        // A_box = σ(0); σ(1) and σ(5) give A_tri + A_int = −8.719 and 5 A_tri + A_int = −4.1134.
        let m = GgfModel::from_benchmarks(&paper().ggf).unwrap();
        for (got, want) in m.coefficients.iter().zip([29.23, 1.1514, -9.8704]) {
            assert!(close(*got, want), "{:?}", m.coefficients);
        }
    }

    #[test]
    fn models_reproduce_their_benchmarks() {
        let t = paper();
        let ggf = GgfModel::from_benchmarks(&t.ggf).unwrap();
        for p in &t.ggf {
            assert!(close(ggf.yield_at(p.kl, p.kt), p.events));
        }
        let vbf = VbfModel::from_benchmarks(&t.vbf).unwrap();
        for p in &t.vbf {
            assert!(close(vbf.yield_at(p.cv, p.c2v, p.kl), p.events));
        }
        let want = [0.158, 51.01, 42.8663, -5.0464, 4.5214, -93.3913];
        for (got, want) in vbf.coefficients.iter().zip(want) {
            assert!(close(*got, want), "{:?}", vbf.coefficients);
        }
    }

    #[test]
    fn ggf_solves_from_any_three_distinct_points_and_general_kt() {
        let truth = GgfModel {
            coefficients: [3.0, 0.5, -2.0],
        };
        let points = [(-2.0, 1.0), (3.0, 1.2), (10.0, 0.8)].map(|(kl, kt)| GgfBenchmark {
            kl,
            kt,
            events: truth.yield_at(kl, kt),
        });
        let fitted = GgfModel::from_benchmarks(&points).unwrap();
        for (a, b) in fitted.coefficients.iter().zip(truth.coefficients) {
            assert!(close(*a, b));
        }
    }

    #[test]
    fn degenerate_or_miscounted_benchmarks_are_errors() {
        let mut t = paper();
        t.ggf[2].kl = 1.0;
        assert!(matches!(
            GgfModel::from_benchmarks(&t.ggf),
            Err(StatsError::Singular { process: "ggF" })
        ));
        let mut t = paper();
        t.vbf[5] = VbfBenchmark {
            cv: 1.0,
            c2v: 1.0,
            kl: 1.0,
            events: 0.118,
        };
        assert!(matches!(
            VbfModel::from_benchmarks(&t.vbf),
            Err(StatsError::Singular { process: "VBF" })
        ));
        let t = paper();
        assert!(matches!(
            GgfModel::from_benchmarks(&t.ggf[..2]),
            Err(StatsError::BenchmarkCount { got: 2, .. })
        ));
    }

    #[test]
    fn signal_model_adds_vbf_when_present() {
        let mut t = paper();
        let both = SignalModel::from_table(&t).unwrap();
        assert!(close(
            both.yield_at(&Couplings::sm_with_kl(1.0)),
            20.511 + 0.118
        ));
        t.vbf.clear();
        let ggf_only = SignalModel::from_table(&t).unwrap();
        assert!(close(ggf_only.yield_at(&Couplings::sm_with_kl(0.0)), 29.23));
    }
}
