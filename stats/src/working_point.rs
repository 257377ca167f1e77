//! Working-point optimisation: Z_A of the signal against the summed background at each
//! threshold of a scan, and the threshold that maximises it (appendix "Determination of
//! optimal working points" of the paper).

use crate::error::{Result, StatsError, finite, non_negative};
use crate::significance::asimov_significance_rel;

/// Weighted counts of one process passing each threshold of a scan.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProcessCounts<'a> {
    /// Process name, for error messages.
    pub name: &'a str,
    /// Whether the process counts as signal (summed into s) or background (into b).
    pub is_signal: bool,
    /// Weighted count passing each threshold, in the order of the thresholds.
    pub passing: &'a [f64],
}

/// Signal, background and significance at one threshold.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WorkingPoint {
    /// The threshold.
    pub threshold: f64,
    /// Summed signal passing.
    pub signal: f64,
    /// Summed background passing.
    pub background: f64,
    /// Z_A, or `None` where it is undefined (s ≤ 0 or b ≤ 0, e.g. a threshold past every event).
    pub significance: Option<f64>,
}

/// s, b and Z_A (with σ_b = `rel_unc_background` × b) at every threshold.
pub fn scan_working_points(
    thresholds: &[f64],
    processes: &[ProcessCounts],
    rel_unc_background: f64,
) -> Result<Vec<WorkingPoint>> {
    non_negative("relative background uncertainty", rel_unc_background)?;
    for p in processes {
        if p.passing.len() != thresholds.len() {
            return Err(StatsError::LengthMismatch {
                what: format!("passing counts of process {}", p.name),
                got: p.passing.len(),
                expected: thresholds.len(),
            });
        }
        for &count in p.passing {
            finite("passing count", count)?;
        }
    }
    thresholds
        .iter()
        .enumerate()
        .map(|(i, &threshold)| {
            let total = |signal: bool| -> f64 {
                processes
                    .iter()
                    .filter(|p| p.is_signal == signal)
                    .map(|p| p.passing[i])
                    .sum()
            };
            let (signal, background) = (total(true), total(false));
            let significance = if signal > 0.0 && background > 0.0 {
                Some(asimov_significance_rel(
                    signal,
                    background,
                    rel_unc_background,
                )?)
            } else {
                None
            };
            Ok(WorkingPoint {
                threshold: finite("threshold", threshold)?,
                signal,
                background,
                significance,
            })
        })
        .collect()
}

/// The point of highest Z_A among those with at least `min_background` background events
/// (a floor that keeps the optimum off thresholds where a few large MC weights fake a tiny b);
/// `None` if no point qualifies.
pub fn best_working_point(points: &[WorkingPoint], min_background: f64) -> Option<WorkingPoint> {
    points
        .iter()
        .filter(|p| p.background >= min_background)
        .filter_map(|p| p.significance.map(|z| (z, p)))
        .max_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, p)| *p)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::significance::asimov_significance;

    fn example() -> Vec<WorkingPoint> {
        let processes = [
            ProcessCounts {
                name: "ggF HH",
                is_signal: true,
                passing: &[10.0, 5.0, 0.0],
            },
            ProcessCounts {
                name: "QCD",
                is_signal: false,
                passing: &[100.0, 10.0, 0.0],
            },
            ProcessCounts {
                name: "ttbar",
                is_signal: false,
                passing: &[50.0, 2.0, 0.0],
            },
        ];
        scan_working_points(&[0.5, 0.9, 0.99], &processes, 0.0).unwrap()
    }

    #[test]
    fn sums_processes_and_computes_z() {
        let wp = example();
        assert_eq!((wp[0].signal, wp[0].background), (10.0, 150.0));
        assert_eq!((wp[1].signal, wp[1].background), (5.0, 12.0));
        assert_eq!(
            wp[1].significance,
            Some(asimov_significance(5.0, 12.0, 0.0).unwrap())
        );
        assert_eq!(wp[2].significance, None);
    }

    #[test]
    fn optimum_respects_the_background_floor() {
        let wp = example();
        assert_eq!(best_working_point(&wp, 0.0).unwrap().threshold, 0.9);
        assert_eq!(best_working_point(&wp, 20.0).unwrap().threshold, 0.5);
        assert!(best_working_point(&wp, 1e6).is_none());
    }

    #[test]
    fn bad_inputs_are_errors() {
        let short = [ProcessCounts {
            name: "QCD",
            is_signal: false,
            passing: &[1.0],
        }];
        let err = scan_working_points(&[0.1, 0.2], &short, 0.0).unwrap_err();
        assert!(err.to_string().contains("QCD"));
        let nan = [ProcessCounts {
            name: "QCD",
            is_signal: false,
            passing: &[f64::NAN],
        }];
        assert!(scan_working_points(&[0.1], &nan, 0.0).is_err());
        assert!(scan_working_points(&[0.1], &[], -1.0).is_err());
    }
}
