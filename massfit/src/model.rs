//! The fit model on the grid: a rotated 2D DCB peak plus its mirror about the diagonal, and
//! the symmetric smooth background, with their bounds and analytic Jacobian.

use crate::dcb::{Tails, log_dcb};
use crate::grid::{GRID_SIZE, MASS_MAX, MASS_MIN, cell_centre};
use crate::lm::Residuals;
use serde::{Deserialize, Serialize};
use std::f64::consts::FRAC_PI_4;

/// One 2D DCB peak, A · DCB(x_rot) · DCB(y_rot); the model always adds its mirror
/// DCB(y, x). Widths are separate per rotated axis (a rotation of a round core would be
/// meaningless); the tails are shared by the two axes.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Peak {
    /// Amplitude A (≥ 0).
    pub amplitude: f64,
    /// Centre along m_h1, GeV.
    pub m1: f64,
    /// Centre along m_h2, GeV.
    pub m2: f64,
    /// Width along the first rotated axis, GeV.
    pub sigma1: f64,
    /// Width along the second rotated axis, GeV.
    pub sigma2: f64,
    /// Rotation angle, radians.
    pub theta: f64,
    /// Tail parameters shared by both axes.
    pub tails: Tails,
}

/// The smooth background A_bg [1 + s_x (x − x_c) + s_y (y − y_c) + l_x ln(x/x_c) + l_y ln(y/y_c)];
/// the model uses B(x, y) + B(y, x).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Background {
    /// Amplitude A_bg (≥ 0; 1 when omitted in a file).
    #[serde(default = "unit_amplitude")]
    pub amplitude: f64,
    /// Reference point x_c, GeV.
    pub x_c: f64,
    /// Reference point y_c, GeV.
    pub y_c: f64,
    /// Linear slope along x, 1/GeV.
    pub s_x: f64,
    /// Linear slope along y, 1/GeV.
    pub s_y: f64,
    /// Logarithmic term along x.
    pub l_x: f64,
    /// Logarithmic term along y.
    pub l_y: f64,
}

/// Parameters of a [`Peak`] in the optimiser's vector.
pub(crate) const PEAK_PARAMS: usize = 10;
/// Parameters of a [`Background`] in the optimiser's vector.
pub(crate) const BACKGROUND_PARAMS: usize = 7;
/// Index of the peak amplitude in the peak's parameters.
pub(crate) const PEAK_AMPLITUDE: usize = 0;

/// Peak bounds: amplitude ≥ 0; centres in [20, 220] GeV (free to leave the grid by two cells,
/// which the peak-exchange logic needs, but not to run away); σ in [2.5, 50]; θ in
/// [−π/4, π/4]; α in [0.5, 3]; n in [1.5, 10].
pub(crate) const PEAK_LOWER: [f64; PEAK_PARAMS] =
    [0.0, 20.0, 20.0, 2.5, 2.5, -FRAC_PI_4, 0.5, 1.5, 0.5, 1.5];
/// Upper peak bounds, see [`PEAK_LOWER`].
pub(crate) const PEAK_UPPER: [f64; PEAK_PARAMS] = [
    f64::INFINITY,
    220.0,
    220.0,
    50.0,
    50.0,
    FRAC_PI_4,
    3.0,
    10.0,
    3.0,
    10.0,
];
/// Background bounds: amplitude ≥ 0; centres in [40, 200]; slopes in [−0.01, 0.01];
/// log terms in [−0.5, 0.5].
pub(crate) const BACKGROUND_LOWER: [f64; BACKGROUND_PARAMS] =
    [0.0, 40.0, 40.0, -0.01, -0.01, -0.5, -0.5];
/// Upper background bounds, see [`BACKGROUND_LOWER`].
pub(crate) const BACKGROUND_UPPER: [f64; BACKGROUND_PARAMS] =
    [f64::INFINITY, 200.0, 200.0, 0.01, 0.01, 0.5, 0.5];

impl Peak {
    /// The optimiser's parameter vector.
    pub(crate) fn to_params(self) -> [f64; PEAK_PARAMS] {
        let t = self.tails;
        [
            self.amplitude,
            self.m1,
            self.m2,
            self.sigma1,
            self.sigma2,
            self.theta,
            t.alpha_lo,
            t.n_lo,
            t.alpha_hi,
            t.n_hi,
        ]
    }

    /// Inverse of [`Peak::to_params`]; `p` holds at least [`PEAK_PARAMS`] values.
    pub(crate) fn from_params(p: &[f64]) -> Self {
        Self {
            amplitude: p[0],
            m1: p[1],
            m2: p[2],
            sigma1: p[3],
            sigma2: p[4],
            theta: p[5],
            tails: Tails {
                alpha_lo: p[6],
                n_lo: p[7],
                alpha_hi: p[8],
                n_hi: p[9],
            },
        }
    }

    /// Whether both centres lie in the physical window [40, 200] GeV.
    pub fn inside_window(&self) -> bool {
        let inside = |m: f64| (MASS_MIN..=MASS_MAX).contains(&m);
        inside(self.m1) && inside(self.m2)
    }

    /// The peak plus its mirror, DCB_2D(x, y) + DCB_2D(y, x), at (x, y) GeV.
    pub fn pair_value(&self, x: f64, y: f64) -> f64 {
        PeakTerms::new(&self.to_params()).pair(x, y, None)
    }

    /// The centre folded to m1 ≤ m2.
    pub fn folded_centre(&self) -> (f64, f64) {
        (self.m1.min(self.m2), self.m1.max(self.m2))
    }
}

fn unit_amplitude() -> f64 {
    1.0
}

impl Background {
    /// The symmetric background B(x, y) + B(y, x) at (x, y) GeV.
    pub fn symmetric_value(&self, x: f64, y: f64) -> f64 {
        let one = |x: f64, y: f64| {
            1.0 + self.s_x * (x - self.x_c)
                + self.s_y * (y - self.y_c)
                + self.l_x * (x / self.x_c).ln()
                + self.l_y * (y / self.y_c).ln()
        };
        self.amplitude * (one(x, y) + one(y, x))
    }

    /// The optimiser's parameter vector.
    pub(crate) fn to_params(self) -> [f64; BACKGROUND_PARAMS] {
        [
            self.amplitude,
            self.x_c,
            self.y_c,
            self.s_x,
            self.s_y,
            self.l_x,
            self.l_y,
        ]
    }

    /// Inverse of [`Background::to_params`]; `p` holds at least [`BACKGROUND_PARAMS`] values.
    pub(crate) fn from_params(p: &[f64]) -> Self {
        Self {
            amplitude: p[0],
            x_c: p[1],
            y_c: p[2],
            s_x: p[3],
            s_y: p[4],
            l_x: p[5],
            l_y: p[6],
        }
    }
}

/// Which components a least-squares problem fits, and on which cells.
///
/// Parameters are laid out as the peak's (if any), then the background's (if any). Model
/// and targets are symmetric, so only cells with i ≤ j are listed and each off-diagonal one
/// stands for itself and its mirror: its residual is weighted by √2, which makes Σ r² the
/// sum over the full grid at half the cost.
pub(crate) struct GridProblem<'a> {
    /// Target value of every cell, row-major (symmetric).
    pub target: &'a [f64],
    /// Cells (row-major indices, i ≤ j) that enter the sum of squares.
    pub cells: &'a [usize],
    /// Fit the peak pair.
    pub peak: bool,
    /// Fit the background.
    pub background: bool,
}

impl GridProblem<'_> {
    /// Model value at every cell of the grid for parameters `p` (row-major, 256 values).
    pub fn model_values(&self, p: &[f64]) -> Vec<f64> {
        let (peak, background) = self.terms(p);
        (0..GRID_SIZE * GRID_SIZE)
            .map(|cell| cell_value(peak.as_ref(), background.as_ref(), cell, None))
            .collect()
    }

    /// The components' per-call precomputation for parameters `p`.
    fn terms(&self, p: &[f64]) -> (Option<PeakTerms>, Option<BackgroundTerms>) {
        let offset = PEAK_PARAMS * usize::from(self.peak);
        (
            self.peak.then(|| PeakTerms::new(p)),
            self.background.then(|| BackgroundTerms::new(&p[offset..])),
        )
    }
}

/// Model value at one cell; writes the partials to `grad` (peak's, then background's) if given.
fn cell_value(
    peak: Option<&PeakTerms>,
    background: Option<&BackgroundTerms>,
    cell: usize,
    mut grad: Option<&mut [f64]>,
) -> f64 {
    let (i, j) = (cell / GRID_SIZE, cell % GRID_SIZE);
    let mut value = 0.0;
    let mut offset = 0;
    if let Some(peak) = peak {
        let (x, y) = (cell_centre(i), cell_centre(j));
        value += peak.pair(x, y, grad.as_deref_mut().map(|g| &mut g[..PEAK_PARAMS]));
        offset = PEAK_PARAMS;
    }
    if let Some(bg) = background {
        value += bg.value(i, j, grad.map(|g| &mut g[offset..]));
    }
    value
}

impl Residuals for GridProblem<'_> {
    fn n_residuals(&self) -> usize {
        self.cells.len()
    }

    fn n_params(&self) -> usize {
        PEAK_PARAMS * usize::from(self.peak) + BACKGROUND_PARAMS * usize::from(self.background)
    }

    fn eval(&self, p: &[f64], r: &mut [f64], mut jac: Option<&mut [f64]>) {
        let (m, n) = (self.cells.len(), self.n_params());
        let (peak, background) = self.terms(p);
        let mut grad = [0.0; PEAK_PARAMS + BACKGROUND_PARAMS];
        let grad = &mut grad[..n];
        for (row, &cell) in self.cells.iter().enumerate() {
            let weight = if cell / GRID_SIZE == cell % GRID_SIZE {
                1.0
            } else {
                std::f64::consts::SQRT_2
            };
            grad.fill(0.0);
            let wanted = jac.is_some().then_some(&mut *grad);
            let value = cell_value(peak.as_ref(), background.as_ref(), cell, wanted);
            r[row] = weight * (value - self.target[cell]);
            if let Some(jac) = jac.as_deref_mut() {
                for (k, &g) in grad.iter().enumerate() {
                    jac[k * m + row] = weight * g;
                }
            }
        }
    }
}

/// The peak's parameters with the per-call work (rotation, inverse widths) done once.
struct PeakTerms {
    amplitude: f64,
    m1: f64,
    m2: f64,
    inv_sigma1: f64,
    inv_sigma2: f64,
    sin: f64,
    cos: f64,
    tails: Tails,
}

impl PeakTerms {
    fn new(p: &[f64]) -> Self {
        let peak = Peak::from_params(p);
        let (sin, cos) = peak.theta.sin_cos();
        Self {
            amplitude: peak.amplitude,
            m1: peak.m1,
            m2: peak.m2,
            inv_sigma1: 1.0 / peak.sigma1,
            inv_sigma2: 1.0 / peak.sigma2,
            sin,
            cos,
            tails: peak.tails,
        }
    }

    /// Peak plus mirror at (x, y); adds the partials to `grad` (peak layout) if given.
    fn pair(&self, x: f64, y: f64, mut grad: Option<&mut [f64]>) -> f64 {
        self.term(x, y, grad.as_deref_mut()) + self.term(y, x, grad)
    }

    /// A · DCB(x_rot/σ1) · DCB(y_rot/σ2) with x_rot = dx cos θ + dy sin θ,
    /// y_rot = −dx sin θ + dy cos θ; adds the partials to `grad` if given.
    fn term(&self, x: f64, y: f64, grad: Option<&mut [f64]>) -> f64 {
        let (dx, dy) = (x - self.m1, y - self.m2);
        let u = dx * self.cos + dy * self.sin;
        let v = -dx * self.sin + dy * self.cos;
        let (t1, t2) = (u * self.inv_sigma1, v * self.inv_sigma2);
        let f1 = log_dcb(t1, &self.tails);
        let f2 = log_dcb(t2, &self.tails);
        let shape = (f1.value + f2.value).exp();
        let value = self.amplitude * shape;
        if let Some(g) = grad {
            // ∂/∂t1 and ∂/∂t2 of the term, chained into the geometric parameters.
            let g1 = value * f1.d_t;
            let g2 = value * f2.d_t;
            g[0] += shape;
            g[1] += -g1 * self.cos * self.inv_sigma1 + g2 * self.sin * self.inv_sigma2;
            g[2] += -g1 * self.sin * self.inv_sigma1 - g2 * self.cos * self.inv_sigma2;
            g[3] += -g1 * t1 * self.inv_sigma1;
            g[4] += -g2 * t2 * self.inv_sigma2;
            g[5] += g1 * v * self.inv_sigma1 - g2 * u * self.inv_sigma2;
            g[6] += value * (f1.d_alpha_lo + f2.d_alpha_lo);
            g[7] += value * (f1.d_n_lo + f2.d_n_lo);
            g[8] += value * (f1.d_alpha_hi + f2.d_alpha_hi);
            g[9] += value * (f1.d_n_hi + f2.d_n_hi);
        }
        value
    }
}

/// The background's parameters with the logarithms done once per call: ln x_c, ln y_c and
/// the logs of the 16 cell centres (the only masses the model is evaluated at).
struct BackgroundTerms {
    b: Background,
    ln_xc: f64,
    ln_yc: f64,
    ln_centres: [f64; GRID_SIZE],
}

impl BackgroundTerms {
    fn new(p: &[f64]) -> Self {
        let b = Background::from_params(p);
        Self {
            ln_xc: b.x_c.ln(),
            ln_yc: b.y_c.ln(),
            ln_centres: std::array::from_fn(|i| cell_centre(i).ln()),
            b,
        }
    }

    /// B(x, y) + B(y, x) at the centre of cell (i, j), written as
    /// A [2 + s_x (S − 2x_c) + s_y (S − 2y_c) + l_x (L − 2 ln x_c) + l_y (L − 2 ln y_c)]
    /// with S = x + y, L = ln x + ln y; writes the partials to `grad` if given.
    fn value(&self, i: usize, j: usize, grad: Option<&mut [f64]>) -> f64 {
        let b = &self.b;
        let s = cell_centre(i) + cell_centre(j);
        let l = self.ln_centres[i] + self.ln_centres[j];
        let bracket = 2.0
            + b.s_x * (s - 2.0 * b.x_c)
            + b.s_y * (s - 2.0 * b.y_c)
            + b.l_x * (l - 2.0 * self.ln_xc)
            + b.l_y * (l - 2.0 * self.ln_yc);
        if let Some(g) = grad {
            let a = b.amplitude;
            g[0] = bracket;
            g[1] = a * (-2.0 * b.s_x - 2.0 * b.l_x / b.x_c);
            g[2] = a * (-2.0 * b.s_y - 2.0 * b.l_y / b.y_c);
            g[3] = a * (s - 2.0 * b.x_c);
            g[4] = a * (s - 2.0 * b.y_c);
            g[5] = a * (l - 2.0 * self.ln_xc);
            g[6] = a * (l - 2.0 * self.ln_yc);
        }
        b.amplitude * bracket
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jacobian_matches_finite_differences() {
        let peak = Peak {
            amplitude: 0.05,
            m1: 97.0,
            m2: 131.0,
            sigma1: 12.0,
            sigma2: 21.0,
            theta: 0.3,
            tails: Tails {
                alpha_lo: 1.1,
                n_lo: 3.0,
                alpha_hi: 0.9,
                n_hi: 5.0,
            },
        };
        let bg = Background {
            amplitude: 0.002,
            x_c: 110.0,
            y_c: 130.0,
            s_x: 0.004,
            s_y: -0.003,
            l_x: 0.2,
            l_y: -0.1,
        };
        let p: Vec<f64> = peak.to_params().into_iter().chain(bg.to_params()).collect();
        let target = vec![0.0; 256];
        let cells: Vec<usize> = (0..256).filter(|c| c / 16 <= c % 16).collect();
        let problem = GridProblem {
            target: &target,
            cells: &cells,
            peak: true,
            background: true,
        };
        let n = problem.n_params();
        let rows = cells.len();
        let mut r = vec![0.0; rows];
        let mut jac = vec![0.0; rows * n];
        problem.eval(&p, &mut r, Some(&mut jac));
        // The model is the paper's formula: peak pair plus symmetric background, and the
        // residual weights make Σ r² the sum over all 256 cells.
        let values = problem.model_values(&p);
        let full: f64 = values.iter().map(|v| v * v).sum();
        assert!((r.iter().map(|x| x * x).sum::<f64>() - full).abs() < 1e-12 * full);
        for (c, v) in values.iter().enumerate() {
            let (x, y) = (cell_centre(c / 16), cell_centre(c % 16));
            let direct = peak.pair_value(x, y) + bg.symmetric_value(x, y);
            assert!((v - direct).abs() < 1e-12, "cell {c}");
        }
        for k in 0..n {
            let h = 1e-6 * p[k].abs().max(1e-3);
            let (mut up, mut down) = (p.clone(), p.clone());
            up[k] += h;
            down[k] -= h;
            let (mut ru, mut rd) = (vec![0.0; rows], vec![0.0; rows]);
            problem.eval(&up, &mut ru, None);
            problem.eval(&down, &mut rd, None);
            for row in 0..rows {
                let num = (ru[row] - rd[row]) / (2.0 * h);
                let ana = jac[k * rows + row];
                assert!(
                    (num - ana).abs() < 1e-6 + 1e-4 * ana.abs(),
                    "param {k} row {row}"
                );
            }
        }
    }
}
