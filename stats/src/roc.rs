//! Weighted ROC curves: signal and background yields passing a threshold on a score, with
//! Garwood Poisson bands (the paper's "Uncertainty bands indicate Poisson statistical limits").
//!
//! A weighted count Σw has the statistical precision of n_eff = (Σw)²/Σw² unweighted events,
//! each of weight w_eff = Σw²/Σw (so n_eff · w_eff = Σw). Its band is w_eff times the Garwood
//! interval of n_eff. With no passing events (or Σw ≤ 0, possible with negative weights) the
//! band is [0, w̄ · Garwood_high(0)], w̄ the mean weight of that class over all its events: the
//! yield one event of the sample would give, which is what "zero passing" can hide.

use crate::error::{Result, StatsError, finite};
use crate::poisson::garwood_interval;

/// A yield with its statistical band.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BandedYield {
    /// Σw of the passing events.
    pub value: f64,
    /// Lower end of the band.
    pub low: f64,
    /// Upper end of the band.
    pub high: f64,
    /// n_eff = (Σw)²/Σw² of the passing events (0 if none).
    pub effective_events: f64,
}

/// Signal and background passing `score >= threshold`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RocPoint {
    /// The threshold on the score.
    pub threshold: f64,
    /// Weighted signal yield passing.
    pub signal: BandedYield,
    /// Weighted background yield passing.
    pub background: BandedYield,
}

/// Running Σw and Σw² of one class.
#[derive(Debug, Clone, Copy, Default)]
struct Sums {
    w: f64,
    w2: f64,
    events: usize,
}

impl Sums {
    fn add(&mut self, w: f64) {
        self.w += w;
        self.w2 += w * w;
        self.events += 1;
    }

    /// The yield with its band at confidence `cl`; `mean_weight` is used when nothing passes.
    fn banded(&self, cl: f64, mean_weight: f64) -> Result<BandedYield> {
        if self.w > 0.0 {
            let n_eff = self.w * self.w / self.w2;
            let w_eff = self.w2 / self.w;
            let (low, high) = garwood_interval(n_eff, cl)?;
            Ok(BandedYield {
                value: self.w,
                low: w_eff * low,
                high: w_eff * high,
                effective_events: n_eff,
            })
        } else {
            let (_, high) = garwood_interval(0.0, cl)?;
            Ok(BandedYield {
                value: self.w,
                low: 0.0,
                high: mean_weight.max(0.0) * high,
                effective_events: 0.0,
            })
        }
    }

    fn mean_weight(&self) -> f64 {
        if self.events == 0 {
            0.0
        } else {
            self.w / self.events as f64
        }
    }
}

/// The ROC at each of `thresholds` (any order; the output keeps it) from per-event `scores`,
/// `weights` and `is_signal`, with bands at confidence `cl` (e.g. [`crate::ONE_SIGMA_CL`]).
/// A `None` score is an event of the sample that passes no threshold (as an SQL NULL compares):
/// it counts in its class's mean weight, which sizes the band where nothing passes.
pub fn weighted_roc(
    scores: &[Option<f64>],
    weights: &[f64],
    is_signal: &[bool],
    thresholds: &[f64],
    cl: f64,
) -> Result<Vec<RocPoint>> {
    for (what, len) in [("weights", weights.len()), ("is_signal", is_signal.len())] {
        if len != scores.len() {
            return Err(StatsError::LengthMismatch {
                what: what.into(),
                got: len,
                expected: scores.len(),
            });
        }
    }
    for (&s, &w) in scores.iter().zip(weights) {
        if let Some(s) = s {
            finite("score", s)?;
        }
        finite("weight", w)?;
    }
    for &t in thresholds {
        finite("threshold", t)?;
    }
    let mut totals = [Sums::default(); 2];
    for (&w, &sig) in weights.iter().zip(is_signal) {
        totals[usize::from(sig)].add(w);
    }
    // One sweep: events by decreasing score, thresholds by decreasing value.
    let mut events: Vec<(usize, f64)> = scores
        .iter()
        .enumerate()
        .filter_map(|(e, s)| s.map(|s| (e, s)))
        .collect();
    events.sort_by(|a, b| b.1.total_cmp(&a.1));
    let mut order: Vec<usize> = (0..thresholds.len()).collect();
    order.sort_by(|&a, &b| thresholds[b].total_cmp(&thresholds[a]));

    let mut passing = [Sums::default(); 2];
    let mut next = events.iter().peekable();
    let mut out = vec![None; thresholds.len()];
    for t in order {
        let threshold = thresholds[t];
        while let Some(&&(e, score)) = next.peek() {
            if score < threshold {
                break;
            }
            passing[usize::from(is_signal[e])].add(weights[e]);
            next.next();
        }
        let [bkg, sig] = [0, 1].map(|c| passing[c].banded(cl, totals[c].mean_weight()));
        out[t] = Some(RocPoint {
            threshold,
            signal: sig?,
            background: bkg?,
        });
    }
    Ok(out.into_iter().flatten().collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::poisson::ONE_SIGMA_CL;

    #[test]
    fn counts_and_bands_by_hand() {
        let scores = [0.9, 0.8, 0.7, 0.2, 0.95, 0.5].map(Some);
        let weights = [1.0, 1.0, 2.0, 1.0, 0.5, 3.0];
        let is_signal = [true, true, true, true, false, false];
        let roc = weighted_roc(
            &scores,
            &weights,
            &is_signal,
            &[0.6, 0.99, 0.0],
            ONE_SIGMA_CL,
        )
        .unwrap();
        assert_eq!(
            roc.iter().map(|p| p.threshold).collect::<Vec<_>>(),
            [0.6, 0.99, 0.0]
        );
        // t = 0.6: signal weights 1, 1, 2 → Σw = 4, Σw² = 6, n_eff = 8/3, w_eff = 3/2.
        let s = roc[0].signal;
        assert_eq!(s.value, 4.0);
        assert!((s.effective_events - 8.0 / 3.0).abs() < 1e-12);
        let (l, h) = garwood_interval(8.0 / 3.0, ONE_SIGMA_CL).unwrap();
        assert!((s.low - 1.5 * l).abs() < 1e-12 && (s.high - 1.5 * h).abs() < 1e-12);
        assert!(s.low < s.value && s.value < s.high);
        assert_eq!(roc[0].background.value, 0.5);
        // t = 0.99: nothing passes; the upper band is one mean-weight event's Garwood limit.
        assert_eq!(roc[1].signal.value, 0.0);
        assert!((roc[1].signal.high - 1.25 * 1.841_021_645_009_263_4).abs() < 1e-9);
        assert_eq!(roc[1].background.low, 0.0);
        // t = 0: everything.
        assert_eq!((roc[2].signal.value, roc[2].background.value), (5.0, 3.5));
    }

    #[test]
    fn a_missing_score_passes_nothing_but_sizes_the_empty_band() {
        // Two background events of weight 2 and 4, neither with a score: no threshold keeps
        // them, and the band where nothing passes is the mean weight 3 × Garwood_high(0).
        let scores = [Some(0.9), Some(0.1), None, None];
        let roc = weighted_roc(
            &scores,
            &[1.0, 1.0, 2.0, 4.0],
            &[true, true, false, false],
            &[-1e9, 0.5],
            ONE_SIGMA_CL,
        )
        .unwrap();
        assert_eq!((roc[0].signal.value, roc[0].background.value), (2.0, 0.0));
        assert_eq!(roc[1].signal.value, 1.0);
        let (_, high) = garwood_interval(0.0, ONE_SIGMA_CL).unwrap();
        assert!((roc[0].background.high - 3.0 * high).abs() < 1e-12);
    }

    #[test]
    fn unit_weights_give_plain_garwood_bands() {
        let roc =
            weighted_roc(&[Some(1.0); 5], &[1.0; 5], &[true; 5], &[0.5], ONE_SIGMA_CL).unwrap();
        let (l, h) = garwood_interval(5.0, ONE_SIGMA_CL).unwrap();
        assert!((roc[0].signal.low - l).abs() < 1e-12 && (roc[0].signal.high - h).abs() < 1e-12);
    }

    #[test]
    fn bad_inputs_are_errors() {
        let s = [Some(0.1)];
        assert!(weighted_roc(&s, &[1.0, 2.0], &[true], &[0.0], ONE_SIGMA_CL).is_err());
        assert!(weighted_roc(&[Some(f64::NAN)], &[1.0], &[true], &[0.0], ONE_SIGMA_CL).is_err());
        assert!(weighted_roc(&s, &[1.0], &[true], &[f64::NAN], ONE_SIGMA_CL).is_err());
        assert!(weighted_roc(&s, &[1.0], &[true], &[0.0], 1.5).is_err());
        assert!(weighted_roc(&[None], &[f64::NAN], &[true], &[0.0], ONE_SIGMA_CL).is_err());
    }
}
