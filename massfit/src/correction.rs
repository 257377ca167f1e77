//! The diagonal correction (paper, "Mass window definition"): shift each estimate
//! perpendicular to the diagonal, (m̂1 − δ, m̂2 + δ), so that in every (D, M) bin the
//! distribution of Δ = |m̂2 − m̂1| matches the Δ distribution of the summed per-event
//! p(m_h1, m_h2). δ comes from the CDF transform Δ' = F_target⁻¹(F_source(Δ)), δ = (Δ' − Δ)/2;
//! M = (m̂1 + m̂2)/2 is unchanged.
//!
//! Derived in one pass ([`CorrectionBuilder`], mergeable per thread), stored as JSON, applied
//! in another ([`Correction::apply`]).

use crate::grid::{CELL_WIDTH, GRID_SIZE, Grid, MASS_MIN, N_CELLS};
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Sub-cells per axis used to spread a grid cell's probability uniformly over its area when
/// building the target (M, Δ) distribution: the cell centres alone would make Δ discrete.
const SUBDIVISIONS: usize = 10;

/// Why a correction could not be built, merged, filled or read.
#[derive(Error, Debug)]
pub enum CorrectionError {
    /// Bin edges must be finite, strictly increasing, and at least two.
    #[error("the {0} bin edges must be finite, strictly increasing and at least two")]
    BadEdges(&'static str),
    /// Builders with different binnings cannot be merged.
    #[error("cannot merge correction builders with different binnings")]
    BinningMismatch,
    /// An event's D, masses or weight are not finite.
    #[error("event inputs (D, masses, weight) must be finite")]
    NonFinite,
    /// The JSON could not be read or written.
    #[error("correction JSON: {0}")]
    Json(#[from] serde_json::Error),
    /// The JSON parsed but its tables do not match its binning.
    #[error("correction JSON is inconsistent: {0}")]
    Inconsistent(&'static str),
}

/// Bin edges of the correction: D bins × M bins, each holding a Δ distribution. Values
/// beyond the first or last edge use the first or last bin.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CorrectionBinning {
    /// Edges in the event-tagger score D.
    pub d_edges: Vec<f64>,
    /// Edges in the mean mass M, GeV.
    pub m_edges: Vec<f64>,
    /// Edges in Δ = |m̂2 − m̂1|, GeV; fine bins resolve the diagonal pile-up.
    pub delta_edges: Vec<f64>,
}

impl Default for CorrectionBinning {
    /// D: [0, 0.5, 0.9, 0.99, 1]; M: the grid's 10 GeV cells; Δ: 2 GeV bins up to 160.
    fn default() -> Self {
        let steps = |lo: f64, step: f64, n: usize| (0..=n).map(|k| lo + step * k as f64).collect();
        Self {
            d_edges: vec![0.0, 0.5, 0.9, 0.99, 1.0],
            m_edges: steps(MASS_MIN, CELL_WIDTH, GRID_SIZE),
            delta_edges: steps(0.0, 2.0, 80),
        }
    }
}

impl CorrectionBinning {
    fn validate(&self) -> Result<(), CorrectionError> {
        for (name, edges) in [
            ("D", &self.d_edges),
            ("M", &self.m_edges),
            ("Δ", &self.delta_edges),
        ] {
            let ok = edges.len() >= 2
                && edges.iter().all(|e| e.is_finite())
                && edges.windows(2).all(|w| w[0] < w[1]);
            if !ok {
                return Err(CorrectionError::BadEdges(name));
            }
        }
        Ok(())
    }

    fn n_d(&self) -> usize {
        self.d_edges.len() - 1
    }

    fn n_m(&self) -> usize {
        self.m_edges.len() - 1
    }

    fn n_delta(&self) -> usize {
        self.delta_edges.len() - 1
    }

    /// Index of the (D, M) bin.
    fn dm_bin(&self, d: f64, m: f64) -> usize {
        bin(&self.d_edges, d) * self.n_m() + bin(&self.m_edges, m)
    }
}

/// Bin of `v` in `edges`, clamped to the first and last bin.
fn bin(edges: &[f64], v: f64) -> usize {
    edges[1..edges.len() - 1].partition_point(|&e| e <= v)
}

/// Accumulates events for a [`Correction`]: the weighted Δ histogram of the estimates per
/// (D, M) bin, and the weighted sum of the events' grids per D bin.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CorrectionBuilder {
    binning: CorrectionBinning,
    source: Vec<f64>,
    grids: Vec<f64>,
}

impl CorrectionBuilder {
    /// An empty builder.
    pub fn new(binning: CorrectionBinning) -> Result<Self, CorrectionError> {
        binning.validate()?;
        let n_dm = binning.n_d() * binning.n_m();
        Ok(Self {
            source: vec![0.0; n_dm * binning.n_delta()],
            grids: vec![0.0; binning.n_d() * N_CELLS],
            binning,
        })
    }

    /// Adds one event: its discriminant `d`, estimate (m1, m2), grid p(m_h1, m_h2), weight.
    pub fn fill(
        &mut self,
        d: f64,
        m1: f64,
        m2: f64,
        grid: &Grid,
        weight: f64,
    ) -> Result<(), CorrectionError> {
        if ![d, m1, m2, weight].iter().all(|v| v.is_finite()) {
            return Err(CorrectionError::NonFinite);
        }
        let b = &self.binning;
        let delta = (m2 - m1).abs();
        let src = b.dm_bin(d, 0.5 * (m1 + m2)) * b.n_delta() + bin(&b.delta_edges, delta);
        self.source[src] += weight;
        let offset = bin(&b.d_edges, d) * N_CELLS;
        for (acc, p) in self.grids[offset..offset + N_CELLS]
            .iter_mut()
            .zip(grid.cells())
        {
            *acc += weight * p;
        }
        Ok(())
    }

    /// Adds another builder's events (per-thread accumulators, merged in a fixed order so
    /// the result does not depend on the thread count's scheduling).
    pub fn merge(&mut self, other: &Self) -> Result<(), CorrectionError> {
        if self.binning != other.binning {
            return Err(CorrectionError::BinningMismatch);
        }
        let add = |a: &mut [f64], b: &[f64]| a.iter_mut().zip(b).for_each(|(x, y)| *x += y);
        add(&mut self.source, &other.source);
        add(&mut self.grids, &other.grids);
        Ok(())
    }

    /// Derives the correction from the events seen so far.
    pub fn build(&self) -> Correction {
        let b = &self.binning;
        let (n_m, n_delta) = (b.n_m(), b.n_delta());
        let mut target = vec![0.0; b.n_d() * n_m * n_delta];
        for d_bin in 0..b.n_d() {
            let grid = &self.grids[d_bin * N_CELLS..(d_bin + 1) * N_CELLS];
            spread_grid(
                b,
                grid,
                &mut target[d_bin * n_m * n_delta..(d_bin + 1) * n_m * n_delta],
            );
        }
        let maps = (0..b.n_d() * n_m)
            .map(|k| {
                let range = k * n_delta..(k + 1) * n_delta;
                let source = cdf(&self.source[range.clone()])?;
                let target = cdf(&target[range])?;
                Some(BinMap { source, target })
            })
            .collect();
        Correction {
            binning: b.clone(),
            maps,
        }
    }
}

/// Deposits the summed grid's probability into the (M, Δ) histogram of one D bin, each cell
/// spread uniformly over its area.
fn spread_grid(b: &CorrectionBinning, grid: &[f64], out: &mut [f64]) {
    let sub = CELL_WIDTH / SUBDIVISIONS as f64;
    let share = 1.0 / (SUBDIVISIONS * SUBDIVISIONS) as f64;
    for (cell, &p) in grid.iter().enumerate() {
        if p == 0.0 {
            continue;
        }
        let lo1 = MASS_MIN + CELL_WIDTH * (cell / GRID_SIZE) as f64;
        let lo2 = MASS_MIN + CELL_WIDTH * (cell % GRID_SIZE) as f64;
        for a in 0..SUBDIVISIONS {
            let x = lo1 + sub * (a as f64 + 0.5);
            for c in 0..SUBDIVISIONS {
                let y = lo2 + sub * (c as f64 + 0.5);
                let k = bin(&b.m_edges, 0.5 * (x + y)) * b.n_delta()
                    + bin(&b.delta_edges, (y - x).abs());
                out[k] += p * share;
            }
        }
    }
}

/// Normalised CDF at the bin edges (first value 0, last 1); negative contents count as zero
/// so it is monotone. `None` when the histogram is empty (the bin is left uncorrected).
fn cdf(hist: &[f64]) -> Option<Vec<f64>> {
    let total: f64 = hist.iter().map(|h| h.max(0.0)).sum();
    if !(total > 0.0 && total.is_finite()) {
        return None;
    }
    let mut acc = 0.0;
    let mut out = Vec::with_capacity(hist.len() + 1);
    out.push(0.0);
    for h in hist {
        acc += h.max(0.0);
        out.push((acc / total).min(1.0));
    }
    Some(out)
}

/// The source and target CDFs of Δ in one (D, M) bin, at the Δ edges.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct BinMap {
    source: Vec<f64>,
    target: Vec<f64>,
}

/// A derived correction: its binning and, per (D, M) bin (D-major), the Δ CDFs (`null` for
/// bins without events or without target probability, which are left unchanged).
///
/// Deserialising checks the tables against the binning, so [`Correction::apply`] cannot
/// index out of range whatever file it was read from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "CorrectionFile")]
pub struct Correction {
    binning: CorrectionBinning,
    maps: Vec<Option<BinMap>>,
}

/// The serialised form of a [`Correction`], before its checks.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct CorrectionFile {
    binning: CorrectionBinning,
    maps: Vec<Option<BinMap>>,
}

impl TryFrom<CorrectionFile> for Correction {
    type Error = CorrectionError;

    fn try_from(file: CorrectionFile) -> Result<Self, CorrectionError> {
        let CorrectionFile { binning, maps } = file;
        binning.validate()?;
        if maps.len() != binning.n_d() * binning.n_m() {
            return Err(CorrectionError::Inconsistent("number of (D, M) bins"));
        }
        let n = binning.delta_edges.len();
        let good = |v: &[f64]| {
            v.len() == n && v.iter().all(|x| x.is_finite()) && v.windows(2).all(|w| w[0] <= w[1])
        };
        if !maps
            .iter()
            .flatten()
            .all(|m| good(&m.source) && good(&m.target))
        {
            return Err(CorrectionError::Inconsistent(
                "a Δ CDF is not monotone or has the wrong length",
            ));
        }
        Ok(Self { binning, maps })
    }
}

impl Correction {
    /// The bin edges this correction was derived with.
    pub fn binning(&self) -> &CorrectionBinning {
        &self.binning
    }

    /// Serialises to JSON.
    pub fn to_json(&self) -> Result<String, CorrectionError> {
        Ok(serde_json::to_string_pretty(self)?)
    }

    /// Reads a correction written by [`Correction::to_json`] (checked, see [`Correction`]).
    pub fn from_json(json: &str) -> Result<Self, CorrectionError> {
        Ok(serde_json::from_str(json)?)
    }

    /// The corrected estimate: (m1 − δ, m2 + δ) for m1 ≤ m2 (mirrored otherwise), so the
    /// separation becomes the target quantile of the estimate's source quantile.
    ///
    /// Within a fine Δ bin the source is taken as uniform, and where the event sits in that
    /// bin's CDF step comes from a hash of (D, m1, m2): estimates that share one Δ (all the
    /// ones exactly on the diagonal) are spread over their step instead of all landing on one
    /// Δ', while the map stays a deterministic function of the event. Non-finite inputs and
    /// uncorrected bins are returned unchanged.
    pub fn apply(&self, d: f64, m1: f64, m2: f64) -> (f64, f64) {
        if ![d, m1, m2].iter().all(|v| v.is_finite()) {
            return (m1, m2);
        }
        let b = &self.binning;
        let delta = (m2 - m1).abs();
        let Some(Some(map)) = self.maps.get(b.dm_bin(d, 0.5 * (m1 + m2))) else {
            return (m1, m2);
        };
        let k = bin(&b.delta_edges, delta);
        let u = map.source[k] + unit_hash(d, m1, m2) * (map.source[k + 1] - map.source[k]);
        let half_shift = 0.5 * (quantile(&b.delta_edges, &map.target, u) - delta);
        if m1 <= m2 {
            (m1 - half_shift, m2 + half_shift)
        } else {
            (m1 + half_shift, m2 - half_shift)
        }
    }
}

/// Inverse of the piecewise-linear CDF `cdf` (values at `edges`) at `u`.
fn quantile(edges: &[f64], cdf: &[f64], u: f64) -> f64 {
    // First edge whose CDF reaches u; flat stretches before it carry no probability.
    let k = cdf.partition_point(|&c| c < u).clamp(1, cdf.len() - 1);
    let (c0, c1) = (cdf[k - 1], cdf[k]);
    let frac = if c1 > c0 {
        ((u - c0) / (c1 - c0)).clamp(0.0, 1.0)
    } else {
        0.0
    };
    edges[k - 1] + frac * (edges[k] - edges[k - 1])
}

/// A number in [0, 1) determined by the event's inputs (SplitMix64 finaliser of their bits).
fn unit_hash(d: f64, m1: f64, m2: f64) -> f64 {
    let mut z = d.to_bits() ^ m1.to_bits().rotate_left(21) ^ m2.to_bits().rotate_left(42);
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bins_clamp_at_the_ends() {
        let edges = [0.0, 1.0, 2.0, 3.0];
        assert_eq!(bin(&edges, -5.0), 0);
        assert_eq!(bin(&edges, 0.5), 0);
        assert_eq!(bin(&edges, 1.0), 1);
        assert_eq!(bin(&edges, 2.9), 2);
        assert_eq!(bin(&edges, 99.0), 2);
    }

    #[test]
    fn quantile_inverts_the_cdf() {
        let edges = [0.0, 10.0, 20.0];
        let cdf = [0.0, 0.25, 1.0];
        assert_eq!(quantile(&edges, &cdf, 0.0), 0.0);
        assert!((quantile(&edges, &cdf, 0.125) - 5.0).abs() < 1e-12);
        assert!((quantile(&edges, &cdf, 0.625) - 15.0).abs() < 1e-12);
        assert_eq!(quantile(&edges, &cdf, 1.0), 20.0);
        let h = unit_hash(0.3, 120.0, 130.0);
        assert!((0.0..1.0).contains(&h));
    }

    #[test]
    fn bad_binning_is_an_error() {
        let b = CorrectionBinning {
            m_edges: vec![100.0, 90.0],
            ..CorrectionBinning::default()
        };
        assert!(matches!(
            CorrectionBuilder::new(b),
            Err(CorrectionError::BadEdges("M"))
        ));
    }
}
