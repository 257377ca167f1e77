//! The fit model on the grid: a rotated 2D DCB peak plus its mirror about the diagonal, and
//! the symmetric smooth background, with their bounds and analytic Jacobian.

use crate::dcb::{Tails, log_dcb};
use crate::exp_ln::exp;
use crate::grid::{GRID_SIZE, MASS_MAX, MASS_MIN, cell_centre};
use crate::lm::Residuals;
use hh4b_simd::{self as simd, Kernel};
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
        PeakTerms::new(&self.to_params()).pair(x, y).0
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

/// Rows evaluated together: the fit's loops run over blocks of this many cells, computed
/// side by side in local arrays, which the compiler turns into vector instructions.
const LANES: usize = 8;
type Lanes = [f64; LANES];

/// The cells a problem sums over, as columns, padded to whole blocks of [`LANES`] with rows
/// of weight 0 (their residuals and partials are 0, so they change no sum).
pub(crate) struct Rows {
    /// Cell centre along m_h1, GeV.
    x: Vec<f64>,
    /// Cell centre along m_h2, GeV.
    y: Vec<f64>,
    /// Residual weight: √2 for an off-diagonal cell of the upper triangle (it stands for
    /// itself and its mirror), 1 on the diagonal and when every cell is listed.
    weight: Vec<f64>,
    /// Target value.
    target: Vec<f64>,
    /// x + y, for the background.
    sum: Vec<f64>,
    /// ln x + ln y, for the background.
    log_sum: Vec<f64>,
}

impl Rows {
    /// The cells (row-major indices, i ≤ j) of a symmetric target, each weighted for itself
    /// and its mirror: Σ r² is then the sum over the full grid at half the cost.
    pub fn upper(target: &[f64], cells: &[usize]) -> Self {
        let weight = |cell: usize| {
            if cell / GRID_SIZE == cell % GRID_SIZE {
                1.0
            } else {
                std::f64::consts::SQRT_2
            }
        };
        Self::new(cells.iter().map(|&c| (c, weight(c), target[c])))
    }

    /// Every cell of the grid, unit weights and zero targets: the residuals are the model.
    fn whole_grid() -> Self {
        Self::new((0..GRID_SIZE * GRID_SIZE).map(|c| (c, 1.0, 0.0)))
    }

    fn new(cells: impl Iterator<Item = (usize, f64, f64)>) -> Self {
        let mut rows = Self {
            x: Vec::new(),
            y: Vec::new(),
            weight: Vec::new(),
            target: Vec::new(),
            sum: Vec::new(),
            log_sum: Vec::new(),
        };
        for (cell, weight, target) in cells {
            rows.push(
                cell_centre(cell / GRID_SIZE),
                cell_centre(cell % GRID_SIZE),
                weight,
                target,
            );
        }
        // Padding sits at a cell centre so that every value stays finite.
        while rows.x.len() % LANES != 0 {
            rows.push(cell_centre(0), cell_centre(0), 0.0, 0.0);
        }
        rows
    }

    fn push(&mut self, x: f64, y: f64, weight: f64, target: f64) {
        self.x.push(x);
        self.y.push(y);
        self.weight.push(weight);
        self.target.push(target);
        self.sum.push(x + y);
        self.log_sum.push(x.ln() + y.ln());
    }

    fn len(&self) -> usize {
        self.x.len()
    }
}

/// Which components a least-squares problem fits, and on which cells.
///
/// Parameters are laid out as the peak's (if any), then the background's (if any).
pub(crate) struct GridProblem {
    /// The cells that enter the sum of squares.
    pub rows: Rows,
    /// Fit the peak pair.
    pub peak: bool,
    /// Fit the background.
    pub background: bool,
}

impl GridProblem {
    /// Model value at every cell of the grid for parameters `p` (row-major, 256 values).
    pub fn model_values(&self, p: &[f64]) -> Vec<f64> {
        let whole = GridProblem {
            rows: Rows::whole_grid(),
            ..*self
        };
        let mut values = vec![0.0; whole.rows.len()];
        whole.eval(p, &mut values, None);
        values
    }
}

/// One evaluation of a [`GridProblem`]: residuals into `r`, and the weighted partials,
/// parameter-major (`jac[k * m + row]`), into `jac`, a block of rows at a time.
struct GridEvaluation<'a> {
    problem: &'a GridProblem,
    p: &'a [f64],
    r: &'a mut [f64],
    jac: &'a mut [f64],
}

impl Kernel for GridEvaluation<'_> {
    type Output = ();

    #[inline(always)]
    fn run(self) {
        let Self { problem, p, r, jac } = self;
        let rows = &problem.rows;
        let m = rows.len();
        r.fill(0.0);
        let mut columns = jac;
        if problem.peak {
            let (peak_columns, rest) = columns.split_at_mut(PEAK_PARAMS * m);
            PeakTerms::new(p).add_to(rows, r, peak_columns);
            columns = rest;
        }
        if problem.background {
            let offset = PEAK_PARAMS * usize::from(problem.peak);
            BackgroundTerms::new(&p[offset..]).add_to(rows, r, columns);
        }
        for (row, r) in r.iter_mut().enumerate() {
            *r = rows.weight[row] * (*r - rows.target[row]);
        }
    }
}

impl Residuals for GridProblem {
    fn n_residuals(&self) -> usize {
        self.rows.len()
    }

    fn n_params(&self) -> usize {
        PEAK_PARAMS * usize::from(self.peak) + BACKGROUND_PARAMS * usize::from(self.background)
    }

    fn eval(&self, p: &[f64], r: &mut [f64], jac: Option<&mut [f64]>) {
        let mut scratch = Vec::new();
        let jac = jac.unwrap_or_else(|| {
            scratch.resize(self.n_residuals() * self.n_params(), 0.0);
            &mut scratch
        });
        simd::run(GridEvaluation {
            problem: self,
            p,
            r,
            jac,
        });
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

    /// Peak plus mirror at (x, y) with its partials (peak layout).
    #[inline(always)]
    fn pair(&self, x: f64, y: f64) -> (f64, [f64; PEAK_PARAMS]) {
        let (a, grad_a) = self.term(x, y);
        let (b, grad_b) = self.term(y, x);
        (a + b, std::array::from_fn(|k| grad_a[k] + grad_b[k]))
    }

    /// Adds the pair's value at every row to `values` and writes its weighted partials to
    /// the ten columns of `columns`.
    #[inline(always)]
    fn add_to(&self, rows: &Rows, values: &mut [f64], columns: &mut [f64]) {
        let m = rows.len();
        for block in (0..m).step_by(LANES) {
            let lanes = block..block + LANES;
            let (x, y, weight) = (
                &rows.x[lanes.clone()],
                &rows.y[lanes.clone()],
                &rows.weight[lanes.clone()],
            );
            let mut value: Lanes = [0.0; LANES];
            let mut grad = [[0.0; LANES]; PEAK_PARAMS];
            for l in 0..LANES {
                let (pair, partials) = self.pair(x[l], y[l]);
                value[l] = pair;
                for k in 0..PEAK_PARAMS {
                    grad[k][l] = weight[l] * partials[k];
                }
            }
            for (v, add) in values[lanes.clone()].iter_mut().zip(value) {
                *v += add;
            }
            for (k, g) in grad.iter().enumerate() {
                columns[k * m + block..][..LANES].copy_from_slice(g);
            }
        }
    }

    /// A · DCB(x_rot/σ1) · DCB(y_rot/σ2) with x_rot = dx cos θ + dy sin θ,
    /// y_rot = −dx sin θ + dy cos θ, and its partials.
    #[inline(always)]
    fn term(&self, x: f64, y: f64) -> (f64, [f64; PEAK_PARAMS]) {
        let (dx, dy) = (x - self.m1, y - self.m2);
        let u = dx * self.cos + dy * self.sin;
        let v = -dx * self.sin + dy * self.cos;
        let (t1, t2) = (u * self.inv_sigma1, v * self.inv_sigma2);
        let f1 = log_dcb(t1, &self.tails);
        let f2 = log_dcb(t2, &self.tails);
        let shape = exp(f1.value + f2.value);
        let value = self.amplitude * shape;
        // ∂/∂t1 and ∂/∂t2 of the term, chained into the geometric parameters.
        let g1 = value * f1.d_t;
        let g2 = value * f2.d_t;
        let grad = [
            shape,
            -g1 * self.cos * self.inv_sigma1 + g2 * self.sin * self.inv_sigma2,
            -g1 * self.sin * self.inv_sigma1 - g2 * self.cos * self.inv_sigma2,
            -g1 * t1 * self.inv_sigma1,
            -g2 * t2 * self.inv_sigma2,
            g1 * v * self.inv_sigma1 - g2 * u * self.inv_sigma2,
            value * (f1.d_alpha_lo + f2.d_alpha_lo),
            value * (f1.d_n_lo + f2.d_n_lo),
            value * (f1.d_alpha_hi + f2.d_alpha_hi),
            value * (f1.d_n_hi + f2.d_n_hi),
        ];
        (value, grad)
    }
}

/// The background's parameters with the logarithms of the reference point done once.
struct BackgroundTerms {
    b: Background,
    ln_xc: f64,
    ln_yc: f64,
}

impl BackgroundTerms {
    fn new(p: &[f64]) -> Self {
        let b = Background::from_params(p);
        Self {
            ln_xc: b.x_c.ln(),
            ln_yc: b.y_c.ln(),
            b,
        }
    }

    /// Adds B(x, y) + B(y, x) at every row to `values`, written as
    /// A [2 + s_x (S − 2x_c) + s_y (S − 2y_c) + l_x (L − 2 ln x_c) + l_y (L − 2 ln y_c)]
    /// with S = x + y, L = ln x + ln y, and writes its weighted partials to the seven
    /// columns of `columns`.
    #[inline(always)]
    fn add_to(&self, rows: &Rows, values: &mut [f64], columns: &mut [f64]) {
        let b = &self.b;
        let a = b.amplitude;
        let m = rows.len();
        let (d_amplitude, rest) = columns.split_at_mut(m);
        let (d_xc, rest) = rest.split_at_mut(m);
        let (d_yc, rest) = rest.split_at_mut(m);
        let (d_sx, rest) = rest.split_at_mut(m);
        let (d_sy, rest) = rest.split_at_mut(m);
        let (d_lx, d_ly) = rest.split_at_mut(m);
        let d_xc_value = a * (-2.0 * b.s_x - 2.0 * b.l_x / b.x_c);
        let d_yc_value = a * (-2.0 * b.s_y - 2.0 * b.l_y / b.y_c);
        for row in 0..m {
            let (s, l, w) = (rows.sum[row], rows.log_sum[row], rows.weight[row]);
            let bracket = 2.0
                + b.s_x * (s - 2.0 * b.x_c)
                + b.s_y * (s - 2.0 * b.y_c)
                + b.l_x * (l - 2.0 * self.ln_xc)
                + b.l_y * (l - 2.0 * self.ln_yc);
            values[row] += a * bracket;
            d_amplitude[row] = w * bracket;
            d_xc[row] = w * d_xc_value;
            d_yc[row] = w * d_yc_value;
            d_sx[row] = w * a * (s - 2.0 * b.x_c);
            d_sy[row] = w * a * (s - 2.0 * b.y_c);
            d_lx[row] = w * a * (l - 2.0 * self.ln_xc);
            d_ly[row] = w * a * (l - 2.0 * self.ln_yc);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_instruction_set_gives_the_same_bits() {
        let p = [
            0.05, 97.0, 131.0, 12.0, 21.0, 0.3, 1.1, 3.0, 0.9, 5.0, 0.002, 110.0, 130.0, 0.004,
            -0.003, 0.2, -0.1,
        ];
        // Every third cell of a ramp: the rows are padded, and both tails and the core occur.
        let target: Vec<f64> = (0..256).map(|c| f64::from(c) * 1e-4).collect();
        let cells: Vec<usize> = (0..256)
            .filter(|c| c / 16 <= c % 16 && c % 3 == 0)
            .collect();
        let problem = GridProblem {
            rows: Rows::upper(&target, &cells),
            peak: true,
            background: true,
        };
        let (m, n) = (problem.n_residuals(), problem.n_params());
        assert_ne!(m, cells.len(), "the rows are padded");
        let evaluate = |isa| {
            let (mut r, mut jac) = (vec![0.0; m], vec![0.0; m * n]);
            let kernel = GridEvaluation {
                problem: &problem,
                p: &p,
                r: &mut r,
                jac: &mut jac,
            };
            simd::run_on(isa, kernel);
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            (bits(&r), bits(&jac))
        };
        let baseline = simd::same_on_every_isa(evaluate);
        assert!(
            baseline.0.iter().any(|&b| b != 0),
            "the residuals are not all zero"
        );
    }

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
            rows: Rows::upper(&target, &cells),
            peak: true,
            background: true,
        };
        let n = problem.n_params();
        let rows = problem.n_residuals();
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
