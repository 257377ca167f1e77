//! The κλ profile-likelihood scan and its confidence intervals (appendix "Likelihood scan
//! configuration" of the paper: 100 points over [−5, 15], intervals where Λ = 3.84).
//!
//! Λ(κλ) = q(κλ) − q_min is evaluated on a grid; q_min is the lowest grid point refined by a
//! golden-section search, and every crossing of the threshold between neighbouring grid points
//! is refined by bisection, so the interval ends do not depend on the grid spacing. A dip
//! below the threshold narrower than the grid spacing can be missed: use more points.

use crate::error::{Result, StatsError, finite, positive};
use crate::likelihood::CountingLikelihood;

/// Bisection and golden-section searches stop at this width in κλ.
const KL_TOLERANCE: f64 = 1e-10;

/// Where and how finely to scan, and the threshold defining the interval.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScanConfig {
    /// Lowest κλ of the grid.
    pub low: f64,
    /// Highest κλ of the grid.
    pub high: f64,
    /// Number of grid points (at least 2).
    pub points: usize,
    /// Λ at the interval ends; 3.84 is the 95% CL for one degree of freedom.
    pub threshold: f64,
}

impl Default for ScanConfig {
    /// The paper's configuration: 100 points over [−5, 15], threshold 3.84.
    fn default() -> Self {
        ScanConfig {
            low: -5.0,
            high: 15.0,
            points: 100,
            threshold: 3.84,
        }
    }
}

/// One grid point of the scan.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScanPoint {
    /// κλ.
    pub kl: f64,
    /// Λ = −2Δln L at κλ.
    pub delta: f64,
}

/// A confidence interval; an end that is `open` lies beyond the scan range (Λ is still below
/// the threshold at the edge) and is reported as the edge.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Interval {
    /// Lower end.
    pub low: f64,
    /// Upper end.
    pub high: f64,
    /// Whether the true lower end lies below the scan range.
    pub low_open: bool,
    /// Whether the true upper end lies above the scan range.
    pub high_open: bool,
}

/// The result of a scan.
#[derive(Debug, Clone, PartialEq)]
pub struct Scan {
    /// Λ on the grid, for plotting.
    pub points: Vec<ScanPoint>,
    /// Best-fit κλ. With Asimov data the SM point and its twin (κλ ≈ 6.94 for the paper's
    /// yields, where s(κλ) = s(1)) are exactly degenerate; either may be reported.
    pub best_kl: f64,
    /// q at the best fit.
    pub q_min: f64,
    /// The disjoint intervals where Λ ≤ threshold, in increasing κλ.
    pub intervals: Vec<Interval>,
}

/// Scans κλ over `config`'s grid with `likelihood` and extracts the intervals.
pub fn scan_kl(likelihood: &CountingLikelihood, config: &ScanConfig) -> Result<Scan> {
    let config = validate(config)?;
    let q = |kl: f64| likelihood.profile(kl).map(|p| p.q);
    let step = (config.high - config.low) / (config.points - 1) as f64;
    let grid: Vec<f64> = (0..config.points)
        .map(|i| config.low + step * i as f64)
        .collect();
    let values = grid.iter().map(|&kl| q(kl)).collect::<Result<Vec<f64>>>()?;

    let lowest = (0..values.len())
        .min_by(|&a, &b| values[a].total_cmp(&values[b]))
        .unwrap_or(0);
    let bracket = (
        grid[lowest.saturating_sub(1)],
        grid[(lowest + 1).min(grid.len() - 1)],
    );
    let (best_kl, q_min) = golden_section(&q, bracket, (grid[lowest], values[lowest]))?;

    let delta = |kl: f64| q(kl).map(|v| v - q_min - config.threshold);
    let mut intervals = Vec::new();
    let inside = |q: f64| q - q_min <= config.threshold;
    // `start` holds the lower end of the interval being walked through, if inside one.
    let mut start = inside(values[0]).then_some((config.low, true));
    for i in 0..grid.len() - 1 {
        if inside(values[i]) == inside(values[i + 1]) {
            continue;
        }
        let crossing = bisect(&delta, grid[i], grid[i + 1])?;
        match start.take() {
            Some((low, low_open)) => intervals.push(Interval {
                low,
                high: crossing,
                low_open,
                high_open: false,
            }),
            None => start = Some((crossing, false)),
        }
    }
    if let Some((low, low_open)) = start {
        intervals.push(Interval {
            low,
            high: config.high,
            low_open,
            high_open: true,
        });
    }
    let points = grid
        .iter()
        .zip(&values)
        .map(|(&kl, &v)| ScanPoint {
            kl,
            delta: v - q_min,
        })
        .collect();
    Ok(Scan {
        points,
        best_kl,
        q_min,
        intervals,
    })
}

/// Rejects grids that cannot be scanned.
fn validate(config: &ScanConfig) -> Result<ScanConfig> {
    finite("scan low", config.low)?;
    finite("scan high", config.high)?;
    positive("scan threshold", config.threshold)?;
    if config.high <= config.low {
        return Err(StatsError::InvalidInput {
            name: "scan high",
            value: config.high,
            reason: "must be above scan low",
        });
    }
    if config.points < 2 {
        return Err(StatsError::InvalidInput {
            name: "scan points",
            value: config.points as f64,
            reason: "need at least 2",
        });
    }
    Ok(*config)
}

/// Minimum of `f` on `bracket` by golden-section search; `best` is the lowest known point,
/// returned if the search finds nothing lower (a minimum at the scan edge).
fn golden_section(
    f: &impl Fn(f64) -> Result<f64>,
    (mut a, mut b): (f64, f64),
    best: (f64, f64),
) -> Result<(f64, f64)> {
    let ratio = (5f64.sqrt() - 1.0) / 2.0;
    let mut c = b - ratio * (b - a);
    let mut d = a + ratio * (b - a);
    let (mut fc, mut fd) = (f(c)?, f(d)?);
    while b - a > KL_TOLERANCE {
        if fc < fd {
            (b, d, fd) = (d, c, fc);
            c = b - ratio * (b - a);
            fc = f(c)?;
        } else {
            (a, c, fc) = (c, d, fd);
            d = a + ratio * (b - a);
            fd = f(d)?;
        }
    }
    let found = if fc < fd { (c, fc) } else { (d, fd) };
    Ok(if found.1 < best.1 { found } else { best })
}

/// The root of `f` between `a` and `b`, where its sign (> 0 or not) differs, by bisection.
fn bisect(f: &impl Fn(f64) -> Result<f64>, mut a: f64, mut b: f64) -> Result<f64> {
    let above_at_a = f(a)? > 0.0;
    while (b - a).abs() > KL_TOLERANCE {
        let mid = 0.5 * (a + b);
        if (f(mid)? > 0.0) == above_at_a {
            a = mid;
        } else {
            b = mid;
        }
    }
    Ok(0.5 * (a + b))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kappa::SignalModel;
    use crate::likelihood::NuisanceTreatment;
    use crate::yields::{Scheme, YieldTable};

    fn likelihood(scale: f64) -> CountingLikelihood {
        let mut t = YieldTable::from_toml_str(crate::PAPER_YIELDS, "paper").unwrap();
        for g in &mut t.ggf {
            g.events *= scale;
        }
        let model = SignalModel::from_table(&t).unwrap();
        let stat = Scheme {
            name: "stat".into(),
            signal: 0.0,
            background: 0.0,
        };
        CountingLikelihood::asimov_sm(model, t.background, &stat, NuisanceTreatment::default())
            .unwrap()
    }

    #[test]
    fn interval_ends_do_not_depend_on_the_grid() {
        let l = likelihood(1.0);
        let coarse = scan_kl(&l, &ScanConfig::default()).unwrap();
        let fine = scan_kl(
            &l,
            &ScanConfig {
                points: 401,
                ..Default::default()
            },
        )
        .unwrap();
        assert_eq!(coarse.intervals.len(), 1);
        let (c, f) = (coarse.intervals[0], fine.intervals[0]);
        assert!((c.low - f.low).abs() < 1e-8 && (c.high - f.high).abs() < 1e-8);
        assert!(!c.low_open && !c.high_open);
        assert!(coarse.q_min.abs() < 1e-9 && coarse.points.len() == 100);
    }

    #[test]
    fn large_signal_gives_two_disjoint_intervals() {
        // Ten times the ggF yield: the bump between the two minima rises above 3.84.
        let scan = scan_kl(&likelihood(10.0), &ScanConfig::default()).unwrap();
        assert_eq!(scan.intervals.len(), 2, "{:?}", scan.intervals);
        let [first, second] = [scan.intervals[0], scan.intervals[1]];
        assert!(first.low < 1.0 && 1.0 < first.high && first.high < second.low);
        assert!(scan.best_kl.abs() < 8.0);
    }

    #[test]
    fn interval_reaching_the_edge_is_open() {
        let config = ScanConfig {
            low: -3.0,
            high: 3.0,
            ..Default::default()
        };
        let scan = scan_kl(&likelihood(1.0), &config).unwrap();
        let i = scan.intervals[0];
        assert!(i.high_open && i.high == 3.0 && !i.low_open);
    }

    #[test]
    fn bad_configs_are_errors() {
        let l = likelihood(1.0);
        for config in [
            ScanConfig {
                points: 1,
                ..Default::default()
            },
            ScanConfig {
                high: -6.0,
                ..Default::default()
            },
            ScanConfig {
                low: f64::NAN,
                ..Default::default()
            },
            ScanConfig {
                threshold: 0.0,
                ..Default::default()
            },
        ] {
            assert!(scan_kl(&l, &config).is_err());
        }
    }
}
