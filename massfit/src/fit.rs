//! The paper's two-stage fit of one event's grid: a primary DCB pair with background, a
//! secondary DCB pair on the masked residual, and the peak exchange.

use crate::dcb::Tails;
use crate::grid::{
    GRID_SIZE, Grid, GridError, N_CELLS, N_MASS_CLASSES, cell_centre, max_bin_lenient,
};
use crate::lm::{LmConfig, minimize};
use crate::model::{
    BACKGROUND_LOWER, BACKGROUND_UPPER, Background, GridProblem, PEAK_AMPLITUDE, PEAK_LOWER,
    PEAK_PARAMS, PEAK_UPPER, Peak, Rows,
};
use serde::{Deserialize, Serialize};

/// Settings of the two-stage fit; the defaults are the paper's (or the issue's) choices.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FitConfig {
    /// Optimiser stopping rules.
    pub lm: LmConfig,
    /// Starting widths of the primary peak (GeV), each from the maximum cell; the first is
    /// the paper's start, the others are extra tries, and the best χ² is kept.
    pub start_sigmas: Vec<f64>,
    /// Also start the primary from a point split across the diagonal, (m − s, m + s) with
    /// s = this (GeV), when the maximum cell touches the diagonal: a peak that merges with
    /// its mirror sits on a saddle that a Gauss–Newton step cannot leave. 0 disables.
    pub diagonal_split: f64,
    /// Starting α of both tails.
    pub start_alpha: f64,
    /// Starting n of both tails.
    pub start_n: f64,
    /// Smallest masking radius around the primary peak and its mirror, GeV.
    pub mask_min_radius: f64,
    /// Masking radius in units of the primary's larger width.
    pub mask_sigmas: f64,
    /// A residual maximum seeds a secondary peak only above this fraction of the largest cell.
    pub secondary_threshold: f64,
    /// Starting widths tried for the secondary peak (GeV); the best χ² is kept.
    pub secondary_start_sigmas: Vec<f64>,
    /// With several starts, each first runs this many optimiser steps; only the best one
    /// continues to `lm.max_iterations`.
    pub screen_iterations: usize,
    /// Fit the secondary peak on every event. The estimate depends on it only through the
    /// peak exchange, which needs it only when the primary lies outside [40, 200] GeV, so by
    /// default it is fitted only then (and refitted after an exchange, as the paper does):
    /// the same (m̂1, m̂2) at about half the cost. `true` fills [`MassFit::secondary`] for
    /// every event, for studies of the residual structure.
    pub secondary_always: bool,
}

impl Default for FitConfig {
    fn default() -> Self {
        Self {
            lm: LmConfig::default(),
            start_sigmas: vec![15.0, 8.0],
            diagonal_split: 5.0,
            start_alpha: 1.5,
            start_n: 3.0,
            mask_min_radius: 15.0,
            mask_sigmas: 2.0,
            secondary_threshold: 0.05,
            secondary_start_sigmas: vec![5.0, 10.0, 20.0],
            screen_iterations: 15,
            secondary_always: false,
        }
    }
}

/// How an event's estimate was obtained.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FitStatus {
    /// The primary fit met a stopping rule.
    Converged,
    /// The primary fit hit the iteration cap; its best point is used.
    MaxIterations,
    /// The fit produced no finite result; the max-bin estimate is used.
    FitFailed,
    /// The scores sum to zero; the max-bin estimate (first cell) is used.
    EmptyGrid,
    /// The scores are non-finite, negative or of the wrong length; the max-bin estimate of
    /// the usable scores is used.
    InvalidScores,
}

impl FitStatus {
    /// Whether the estimate is the max-bin fallback rather than a fit.
    pub fn is_fallback(self) -> bool {
        matches!(
            self,
            Self::FitFailed | Self::EmptyGrid | Self::InvalidScores
        )
    }
}

/// One event's mass estimate. Without an exchange the primary may lie outside [40, 200]
/// (within the centre bounds, [20, 220] GeV).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MassFit {
    /// Estimated m̂_h1 (≤ m̂_h2), GeV; always finite.
    pub m1: f64,
    /// Estimated m̂_h2, GeV; always finite.
    pub m2: f64,
    /// How the estimate was obtained.
    pub status: FitStatus,
    /// Σ (model − p)² over the 256 cells of the final primary fit (primary pair plus
    /// background); for `FitFailed` that of the zero model (Σ p²), 0 without a valid grid.
    pub chi2: f64,
    /// The primary peak (absent for fallbacks).
    pub primary: Option<Peak>,
    /// The background of the primary fit (absent for fallbacks).
    pub background: Option<Background>,
    /// The secondary peak fitted to the masked residual, if one was fitted and found (see
    /// [`FitConfig::secondary_always`]).
    pub secondary: Option<Peak>,
    /// Σ (model − residual)² of the secondary fit over the unmasked cells.
    pub secondary_chi2: Option<f64>,
    /// Whether the peak exchange promoted the secondary peak to primary.
    pub exchanged: bool,
}

impl MassFit {
    fn fallback(status: FitStatus, (m1, m2): (f64, f64), chi2: f64) -> Self {
        Self {
            m1,
            m2,
            status,
            chi2,
            primary: None,
            background: None,
            secondary: None,
            secondary_chi2: None,
            exchanged: false,
        }
    }
}

/// Fits one event's raw scores (136 or 138); never fails: bad scores give a fallback status.
pub fn fit_scores(scores: &[f32], cfg: &FitConfig) -> MassFit {
    match Grid::from_scores(scores) {
        Ok(grid) => fit(&grid, cfg),
        Err(err) => {
            let status = match err {
                GridError::Empty => FitStatus::EmptyGrid,
                GridError::Length(_) | GridError::NonFinite(_) | GridError::Negative(_) => {
                    FitStatus::InvalidScores
                }
            };
            MassFit::fallback(status, max_bin_lenient(scores), 0.0)
        }
    }
}

/// The two-stage fit of one grid (paper, "Two-stage double-sided crystal ball fitting
/// strategy" and "Peak exchange and refinement logic").
pub fn fit(grid: &Grid, cfg: &FitConfig) -> MassFit {
    let data = grid.cells();
    let Some(mut primary) = fit_primary(grid, cfg) else {
        let zero_chi2 = data.iter().map(|d| d * d).sum();
        return MassFit::fallback(FitStatus::FitFailed, grid.max_bin(), zero_chi2);
    };
    let needs_secondary = cfg.secondary_always || !primary.peak.inside_window();
    let mut secondary = needs_secondary
        .then(|| fit_secondary(data, &primary, cfg))
        .flatten();
    let mut exchanged = false;
    if let Some(sec) = secondary.filter(|s| !primary.peak.inside_window() && s.peak.inside_window())
    {
        // A failed refit keeps the original assignment: exchange is a refinement, not a must.
        if let Some(promoted) = refit_promoted(data, sec.peak, primary.background, cfg) {
            primary = promoted;
            secondary = fit_secondary(data, &primary, cfg);
            exchanged = true;
        }
    }
    let (m1, m2) = primary.peak.folded_centre();
    MassFit {
        m1,
        m2,
        status: if primary.converged {
            FitStatus::Converged
        } else {
            FitStatus::MaxIterations
        },
        chi2: primary.chi2,
        primary: Some(primary.peak),
        background: Some(primary.background),
        secondary: secondary.map(|s| s.peak),
        secondary_chi2: secondary.map(|s| s.chi2),
        exchanged,
    }
}

/// Result of a primary-stage fit.
#[derive(Clone, Copy)]
struct PrimaryFit {
    peak: Peak,
    background: Background,
    chi2: f64,
    converged: bool,
}

impl PrimaryFit {
    fn new(s: &Solution) -> Self {
        Self {
            peak: Peak::from_params(&s.params),
            background: Background::from_params(&s.params[PEAK_PARAMS..]),
            chi2: s.chi2,
            converged: s.converged,
        }
    }
}

/// Result of a secondary-stage fit.
#[derive(Clone, Copy)]
struct SecondaryFit {
    peak: Peak,
    chi2: f64,
}

/// A finite optimiser result.
struct Solution {
    params: Vec<f64>,
    chi2: f64,
    converged: bool,
}

/// The cells with i ≤ j, which stand for the whole symmetric grid in the fits.
const UPPER_CELLS: [usize; N_MASS_CLASSES] = {
    let mut cells = [0; N_MASS_CLASSES];
    let (mut i, mut j, mut k) = (0, 0, 0);
    while k < N_MASS_CLASSES {
        cells[k] = i * GRID_SIZE + j;
        k += 1;
        j += 1;
        if j == GRID_SIZE {
            i += 1;
            j = i;
        }
    }
    cells
};

/// The problem of the primary stage: peak pair plus background on all cells.
fn primary_problem(data: &[f64; N_CELLS]) -> GridProblem {
    GridProblem {
        rows: Rows::upper(data, &UPPER_CELLS),
        peak: true,
        background: true,
    }
}

/// Stage one: all parameters free, starting at the maximum cell (folded to m1 ≤ m2) with
/// each configured width, plus the split start for maxima on the diagonal.
fn fit_primary(grid: &Grid, cfg: &FitConfig) -> Option<PrimaryFit> {
    let data = grid.cells();
    let (i, j) = grid.max_cell();
    let mut sorted = *data;
    sorted.sort_by(f64::total_cmp);
    // B(x, y) + B(y, x) starts flat at the median cell, 2 A_bg = median. The reference
    // points differ on purpose: with x_c = y_c, s_x = s_y, l_x = l_y the gradient keeps
    // the x and y terms equal forever (the symmetrised model cannot tell them apart), and
    // that subspace reaches fewer shapes within the bounds.
    let background = Background {
        amplitude: 0.25 * (sorted[N_CELLS / 2 - 1] + sorted[N_CELLS / 2]),
        x_c: 80.0,
        y_c: 160.0,
        s_x: 0.0,
        s_y: 0.0,
        l_x: 0.0,
        l_y: 0.0,
    };
    let amplitude = data[i * GRID_SIZE + j];
    let mut peaks: Vec<Peak> = cfg
        .start_sigmas
        .iter()
        .map(|&s| start_peak(amplitude, i, j, s, cfg))
        .collect();
    if let Some(first) = peaks
        .first()
        .copied()
        .filter(|_| cfg.diagonal_split > 0.0 && j - i <= 1)
    {
        // The pair model is invariant under (m1, m2, σ1, σ2, θ) → (m2, m1, σ2, σ1, −θ); a
        // start on the diagonal lies in that invariant set and the gradient never leaves it.
        let mid = 0.5 * (first.m1 + first.m2);
        peaks.push(Peak {
            m1: mid - cfg.diagonal_split,
            m2: mid + cfg.diagonal_split,
            ..first
        });
    }
    let starts: Vec<Vec<f64>> = peaks
        .iter()
        .map(|p| [p.to_params().as_slice(), &background.to_params()].concat())
        .collect();
    let lower = [PEAK_LOWER.as_slice(), &BACKGROUND_LOWER].concat();
    let upper = [PEAK_UPPER.as_slice(), &BACKGROUND_UPPER].concat();
    best_of(&primary_problem(data), &starts, &lower, &upper, cfg).map(|s| PrimaryFit::new(&s))
}

/// Exchange refit: the promoted peak's shape is held (equal bounds), its amplitude and the
/// background are refitted on all cells.
fn refit_promoted(
    data: &[f64; N_CELLS],
    peak: Peak,
    background: Background,
    cfg: &FitConfig,
) -> Option<PrimaryFit> {
    let shape = peak.to_params();
    let (mut lower, mut upper) = (shape, shape);
    lower[PEAK_AMPLITUDE] = PEAK_LOWER[PEAK_AMPLITUDE];
    upper[PEAK_AMPLITUDE] = PEAK_UPPER[PEAK_AMPLITUDE];
    let lower = [lower.as_slice(), &BACKGROUND_LOWER].concat();
    let upper = [upper.as_slice(), &BACKGROUND_UPPER].concat();
    let start = [shape.as_slice(), &background.to_params()].concat();
    solve(&primary_problem(data), &start, &lower, &upper, &cfg.lm).map(|s| PrimaryFit::new(&s))
}

/// Stage two: mask the primary peak and its mirror, seed at the strongest local maximum of
/// the residual, fit a peak pair (no background: the residual has it removed) from each
/// starting width and keep the best.
fn fit_secondary(
    data: &[f64; N_CELLS],
    primary: &PrimaryFit,
    cfg: &FitConfig,
) -> Option<SecondaryFit> {
    let params = [
        primary.peak.to_params().as_slice(),
        &primary.background.to_params(),
    ]
    .concat();
    let model = primary_problem(data).model_values(&params);
    let residual: Vec<f64> = data.iter().zip(&model).map(|(d, m)| d - m).collect();

    let p = &primary.peak;
    let radius = cfg
        .mask_min_radius
        .max(cfg.mask_sigmas * p.sigma1.max(p.sigma2));
    let masked = |cell: usize| {
        let (x, y) = (cell_centre(cell / GRID_SIZE), cell_centre(cell % GRID_SIZE));
        (x - p.m1).hypot(y - p.m2) <= radius || (x - p.m2).hypot(y - p.m1) <= radius
    };
    // The mask is symmetric like the residual, so the upper triangle stands for all cells.
    let unmasked: Vec<usize> = UPPER_CELLS.into_iter().filter(|&c| !masked(c)).collect();
    let threshold = cfg.secondary_threshold * data.iter().fold(0.0, |a: f64, &b| a.max(b));
    let (i, j) = strongest_local_max(&residual, masked, threshold)?;

    let problem = GridProblem {
        rows: Rows::upper(&residual, &unmasked),
        peak: true,
        background: false,
    };
    let amplitude = residual[i * GRID_SIZE + j];
    let starts: Vec<Vec<f64>> = cfg
        .secondary_start_sigmas
        .iter()
        .map(|&sigma| start_peak(amplitude, i, j, sigma, cfg).to_params().to_vec())
        .collect();
    best_of(&problem, &starts, &PEAK_LOWER, &PEAK_UPPER, cfg).map(|s| SecondaryFit {
        peak: Peak::from_params(&s.params),
        chi2: s.chi2,
    })
}

/// The best of several starts. Each runs for a short screening budget and only the best is
/// continued to the full budget: most of the cost of several starts would be spent in the
/// slow tails of the losing ones.
fn best_of(
    problem: &GridProblem,
    starts: &[Vec<f64>],
    lower: &[f64],
    upper: &[f64],
    cfg: &FitConfig,
) -> Option<Solution> {
    if let [only] = starts {
        return solve(problem, only, lower, upper, &cfg.lm);
    }
    let screen = LmConfig {
        max_iterations: cfg.screen_iterations.min(cfg.lm.max_iterations),
        ..cfg.lm
    };
    let best = starts
        .iter()
        .filter_map(|s| solve(problem, s, lower, upper, &screen))
        .min_by(|a, b| a.chi2.total_cmp(&b.chi2))?;
    if best.converged {
        return Some(best);
    }
    let rest = LmConfig {
        max_iterations: cfg.lm.max_iterations - screen.max_iterations,
        ..cfg.lm
    };
    // A continuation that fails numerically keeps the screened point.
    solve(problem, &best.params, lower, upper, &rest).or(Some(best))
}

/// One optimiser run; `None` unless the result is finite.
fn solve(
    problem: &GridProblem,
    start: &[f64],
    lower: &[f64],
    upper: &[f64],
    lm: &LmConfig,
) -> Option<Solution> {
    let res = minimize(problem, start, lower, upper, lm).ok()?;
    let finite = res.chi2.is_finite() && res.params.iter().all(|p| p.is_finite());
    finite.then_some(Solution {
        params: res.params,
        chi2: res.chi2,
        converged: res.converged,
    })
}

/// The unmasked cell (i ≤ j) whose residual is at least `threshold` and no smaller than any
/// unmasked neighbour's, with the largest residual (the first one on ties).
fn strongest_local_max(
    residual: &[f64],
    masked: impl Fn(usize) -> bool,
    threshold: f64,
) -> Option<(usize, usize)> {
    let mut best: Option<(usize, f64)> = None;
    for c in UPPER_CELLS {
        let (i, j) = (c / GRID_SIZE, c % GRID_SIZE);
        let v = residual[c];
        if masked(c) || v < threshold || v <= 0.0 || best.is_some_and(|(_, b)| v <= b) {
            continue;
        }
        let rows = i.saturating_sub(1)..=(i + 1).min(GRID_SIZE - 1);
        let cols = j.saturating_sub(1)..=(j + 1).min(GRID_SIZE - 1);
        let is_max = rows
            .flat_map(|a| cols.clone().map(move |b| a * GRID_SIZE + b))
            .filter(|&n| n != c && !masked(n))
            .all(|n| residual[n] <= v);
        if is_max {
            best = Some((c, v));
        }
    }
    best.map(|(c, _)| (c / GRID_SIZE, c % GRID_SIZE))
}

fn start_peak(amplitude: f64, i: usize, j: usize, sigma: f64, cfg: &FitConfig) -> Peak {
    Peak {
        amplitude,
        m1: cell_centre(i),
        m2: cell_centre(j),
        sigma1: sigma,
        sigma2: sigma,
        theta: 0.0,
        tails: Tails {
            alpha_lo: cfg.start_alpha,
            n_lo: cfg.start_n,
            alpha_hi: cfg.start_alpha,
            n_hi: cfg.start_n,
        },
    }
}
