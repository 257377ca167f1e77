//! ROC curves scaled to yields: for each strategy a SQL query gives every event's `score`,
//! `weight` and `is_signal`; the curve is the signal yield against the background yield passing
//! `score ≥ threshold`, with Garwood Poisson bands on the background, several strategies on
//! one log-log PNG (the paper's Fig. "ROC comparison").
//!
//! A NULL score is an event of the strategy's sample that no threshold keeps (a strategy
//! `SELECT CASE WHEN <window> THEN d END AS score ...` keeps the events outside its window in
//! the sample). A strategy whose sample lacks signal or background events has no curve; it is
//! named with the reason, so that one sparse strategy does not take down the others (and a
//! job's validation plot of sparse samples is drawn empty, saying why, rather than failing
//! the job; `hh4b roc` refuses a plot with no curve at all).

use crate::catalog::Catalog;
use crate::error::{Result, YieldsError};
use crate::working_point::{default_thresholds, downcast};
use datafusion::arrow::array::{Array, BooleanArray, Float64Array};
use hh4b_plot::{Axis, Band, LineChart, Series, line_chart};
use hh4b_stats::{ONE_SIGMA_CL, RocPoint, weighted_roc};
use std::path::Path;

/// A selection strategy: a name for the legend and a query giving `score`, `weight`, `is_signal`.
#[derive(Debug, Clone, PartialEq)]
pub struct Strategy {
    /// Legend entry.
    pub name: String,
    /// The query.
    pub sql: String,
}

impl std::str::FromStr for Strategy {
    type Err = String;

    /// `NAME=SQL`.
    fn from_str(s: &str) -> std::result::Result<Strategy, String> {
        match s.split_once('=') {
            Some((name, sql)) if !name.trim().is_empty() && !sql.trim().is_empty() => {
                Ok(Strategy {
                    name: name.trim().to_string(),
                    sql: sql.trim().to_string(),
                })
            }
            _ => Err(format!(
                "strategy '{s}' is not NAME=SQL (a query giving score, weight, is_signal)"
            )),
        }
    }
}

/// One strategy's curve.
#[derive(Debug, Clone, PartialEq)]
pub struct RocCurve {
    /// The strategy's name.
    pub name: String,
    /// Points from the loosest threshold to the tightest; empty when `missing` says why.
    pub points: Vec<RocPoint>,
    /// Why the strategy has no curve (its sample lacks signal or background events).
    pub missing: Option<String>,
}

/// Thresholds for a curve: the default working-point scan plus the signal scores' quantiles,
/// so that the curve is smooth wherever the signal is.
fn thresholds_for(scores: &[Option<f64>], is_signal: &[bool]) -> Vec<f64> {
    let mut signal: Vec<f64> = scores
        .iter()
        .zip(is_signal)
        .filter_map(|(x, s)| x.filter(|_| *s))
        .collect();
    signal.sort_by(f64::total_cmp);
    let mut t = default_thresholds();
    if !signal.is_empty() {
        t.extend((0..200).map(|k| signal[k * (signal.len() - 1) / 199]));
    }
    t.sort_by(f64::total_cmp);
    t.dedup();
    t
}

/// Runs each strategy's query and computes its curve (a strategy without one says why).
pub fn roc_curves(catalog: &Catalog, strategies: &[Strategy]) -> Result<Vec<RocCurve>> {
    strategies.iter().map(|s| roc_curve(catalog, s)).collect()
}

/// One strategy's events (score, weight, is_signal) and its curve.
fn roc_curve(catalog: &Catalog, s: &Strategy) -> Result<RocCurve> {
    let result = catalog.sql(
        &s.name,
        &format!(
            "SELECT CAST(score AS DOUBLE) AS score, CAST(weight AS DOUBLE) AS weight, \
             CAST(is_signal AS BOOLEAN) AS is_signal FROM ({}) AS strategy",
            s.sql
        ),
    )?;
    let (mut scores, mut weights, mut is_signal) = (Vec::new(), Vec::new(), Vec::new());
    for batch in &result.batches {
        let get = |n: &str| {
            batch.column_by_name(n).ok_or_else(|| {
                YieldsError::Result(format!("strategy '{}' gives no column {n}", s.name))
            })
        };
        let score = downcast::<Float64Array>(get("score")?, "score")?;
        let weight = downcast::<Float64Array>(get("weight")?, "weight")?;
        let signal = downcast::<BooleanArray>(get("is_signal")?, "is_signal")?;
        for i in 0..batch.num_rows() {
            if weight.is_null(i) || signal.is_null(i) {
                return Err(YieldsError::Result(format!(
                    "strategy '{}': row {i} has a null weight or is_signal",
                    s.name
                )));
            }
            scores.push((!score.is_null(i)).then(|| score.value(i)));
            weights.push(weight.value(i));
            is_signal.push(signal.value(i));
        }
    }
    let missing = match (is_signal.iter().any(|&x| x), is_signal.iter().any(|&x| !x)) {
        (true, true) => None,
        (false, _) => Some("no signal events"),
        (true, false) => Some("no background events"),
    };
    let points = match missing {
        Some(_) => Vec::new(),
        None => {
            let thresholds = thresholds_for(&scores, &is_signal);
            weighted_roc(&scores, &weights, &is_signal, &thresholds, ONE_SIGMA_CL)
                .map_err(|e| YieldsError::Result(format!("strategy '{}': {e}", s.name)))?
        }
    };
    Ok(RocCurve {
        name: s.name.clone(),
        points,
        missing: missing.map(String::from),
    })
}

/// Draws the curves on one PNG: signal yield (x) against background yield (y), log axes, with
/// the background's 68% Poisson band.
pub fn plot_roc(path: &Path, curves: &[RocCurve], luminosity_fb: Option<f64>) -> Result<()> {
    let series = curves
        .iter()
        .map(|c| {
            let kept: Vec<&RocPoint> = c.points.iter().filter(|p| p.signal.value > 0.0).collect();
            Series {
                name: match &c.missing {
                    Some(why) => format!("{} ({why})", c.name),
                    None => c.name.clone(),
                },
                points: kept
                    .iter()
                    .map(|p| (p.signal.value, p.background.value))
                    .collect(),
                band: kept
                    .iter()
                    .map(|p| Band {
                        x: p.signal.value,
                        low: p.background.low,
                        high: p.background.high,
                    })
                    .collect(),
            }
        })
        .collect();
    let title = match luminosity_fb {
        Some(l) => format!("ROC scaled to yields, {l} fb⁻¹"),
        None => "ROC scaled to yields".to_string(),
    };
    let chart = LineChart {
        title,
        x: Axis::log("signal yield"),
        y: Axis::log("background yield (band: 68% Poisson)"),
        series,
        markers: Vec::new(),
    };
    line_chart(path, &[chart]).map_err(|e| YieldsError::Output(e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strategy_is_name_equals_query() {
        let s: Strategy = "jet-free = SELECT d AS score, weight, is_signal FROM events WHERE x = 1"
            .parse()
            .unwrap();
        assert_eq!(s.name, "jet-free");
        assert!(s.sql.ends_with("x = 1"));
        assert!("no-query".parse::<Strategy>().is_err());
        assert!("=SELECT 1".parse::<Strategy>().is_err());
    }

    #[test]
    fn thresholds_follow_the_signal() {
        let scores = [0.1, 0.2, 0.3, 0.4];
        let t = thresholds_for(&scores.map(Some), &[true, true, false, true]);
        assert!(t.contains(&0.4) && t.contains(&0.1));
        assert!(t.windows(2).all(|w| w[0] < w[1]));
    }
}
