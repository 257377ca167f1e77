//! Working-point optimisation over an ntuple table: the weighted yield of every process in the
//! signal region passing `score > threshold` for a scan of thresholds (fine near 1, where the
//! paper's working point D > 0.9998996 lies), s, b and Z_A at each, and the optimum.
//!
//! The paper's QCD trick (S-appendix "ROC curves"): at tight thresholds too few QCD events are
//! left in the ellipse, so QCD is counted in a looser window (a circle of radius 45 GeV around
//! (125, 125)) and scaled into the region by a transfer factor TF = Σw(region) / Σw(loose
//! window), measured on the events that pass the selection before any threshold (QCD is about
//! flat in the mass plane, so the factor does not depend on the threshold).

use crate::catalog::{Catalog, QueryResult};
use crate::error::{Result, YieldsError};
use datafusion::arrow::array::{
    Array, ArrayRef, BooleanArray, Float64Array, RecordBatch, StringArray,
};
use hh4b_plot::{Axis, LineChart, Marker, Series, line_chart};
use hh4b_stats::{ProcessCounts, WorkingPoint, best_working_point, scan_working_points};
use std::sync::Arc;

/// The paper's working point on the ensemble discriminant (S-appendix "Event selection").
pub const PAPER_WORKING_POINT: f64 = 0.9998996;

/// The default signal region: the paper's ellipse around (125, 125) GeV with semi-axes 15 and
/// 10 GeV (S-appendix "Event selection").
pub const DEFAULT_REGION: &str = "in_ellipse(m1, m2, 125, 125, 15, 10)";

/// A process counted in a looser window and scaled into the signal region.
#[derive(Debug, Clone, PartialEq)]
pub struct LooseWindow {
    /// The process (the `process` value), e.g. `qcd`.
    pub process: String,
    /// The looser window as a SQL condition, e.g. `in_circle(m1, m2, 125, 125, 45)`.
    pub window: String,
}

/// What to scan.
#[derive(Debug, Clone, PartialEq)]
pub struct ScanRequest {
    /// The table or view (with `process`, `is_signal`, `weight`), usually `events`.
    pub table: String,
    /// The discriminant, a SQL expression.
    pub score: String,
    /// The signal region, a SQL condition, e.g. `in_ellipse(m1, m2, 125, 125, 15, 10)`.
    pub region: String,
    /// Further selection applied to every event (e.g. a trigger path), a SQL condition.
    pub selection: Option<String>,
    /// Thresholds, any order (the result is sorted).
    pub thresholds: Vec<f64>,
    /// σ_b / b used in Z_A.
    pub rel_unc_background: f64,
    /// Background floor for the optimum (keeps it off points where a few weights fake a tiny b).
    pub min_background: f64,
    /// The QCD trick, if wanted.
    pub loose: Option<LooseWindow>,
}

/// One process's yields along the scan.
#[derive(Debug, Clone, PartialEq)]
pub struct ProcessScan {
    /// Process name.
    pub name: String,
    /// Signal or background.
    pub is_signal: bool,
    /// Weighted yield in the region passing each threshold.
    pub passing: Vec<f64>,
}

/// The transfer factor of the QCD trick with its statistical uncertainty.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TransferFactor {
    /// Σw(region) / Σw(loose window) before any threshold.
    pub value: f64,
    /// Its statistical uncertainty (binomial on effective event counts).
    pub uncertainty: f64,
}

/// The outcome of a scan.
#[derive(Debug, Clone, PartialEq)]
pub struct ScanResult {
    /// Thresholds, increasing.
    pub thresholds: Vec<f64>,
    /// Per-process yields.
    pub processes: Vec<ProcessScan>,
    /// s, b, Z_A per threshold.
    pub points: Vec<WorkingPoint>,
    /// The optimum (highest Z_A with b ≥ the floor).
    pub best: Option<WorkingPoint>,
    /// The transfer factor, when the QCD trick is used.
    pub transfer: Option<TransferFactor>,
}

impl ScanResult {
    /// The scan as a result table: threshold, each process's yield, s, b, Z_A (null where
    /// undefined), one row per threshold.
    pub fn table(&self) -> Result<QueryResult> {
        let column = |values: Vec<Option<f64>>| Arc::new(Float64Array::from(values)) as ArrayRef;
        let mut columns = vec![(
            "threshold".to_string(),
            column(self.thresholds.iter().map(|&t| Some(t)).collect()),
        )];
        for p in &self.processes {
            columns.push((
                p.name.clone(),
                column(p.passing.iter().map(|&v| Some(v)).collect()),
            ));
        }
        columns.push((
            "s".into(),
            column(self.points.iter().map(|p| Some(p.signal)).collect()),
        ));
        columns.push((
            "b".into(),
            column(self.points.iter().map(|p| Some(p.background)).collect()),
        ));
        columns.push((
            "Z_A".into(),
            column(self.points.iter().map(|p| p.significance).collect()),
        ));
        let batch = RecordBatch::try_from_iter(columns)
            .map_err(|e| YieldsError::Result(format!("scan table: {e}")))?;
        Ok(QueryResult {
            schema: batch.schema(),
            batches: vec![batch],
        })
    }
}

/// The default scan: 0 to 0.9 in steps of 0.05, then 1 − 10⁻ˣ for x from 1 to 6 in steps of
/// 0.05, and the paper's working point.
pub fn default_thresholds() -> Vec<f64> {
    let mut t: Vec<f64> = (0..19).map(|i| 0.05 * i as f64).collect();
    t.extend((0..=100).map(|i| 1.0 - 10f64.powf(-(1.0 + 0.05 * i as f64))));
    t.push(PAPER_WORKING_POINT);
    t.sort_by(f64::total_cmp);
    t
}

/// One event as the scan reads it.
struct Row {
    score: f64,
    weight: f64,
    in_region: bool,
    in_loose: bool,
}

/// Runs the scan on `catalog`.
pub fn scan(catalog: &Catalog, request: &ScanRequest) -> Result<ScanResult> {
    let mut thresholds = request.thresholds.clone();
    if thresholds.is_empty() {
        return Err(YieldsError::Result("no thresholds to scan".into()));
    }
    thresholds.sort_by(f64::total_cmp);
    let processes = rows_by_process(&catalog.sql("working-point scan", &scan_query(request))?)?;
    let mut transfer = None;
    let mut scans = Vec::new();
    for (name, is_signal, rows) in processes {
        let loose_here = request.loose.as_ref().filter(|l| l.process == name);
        let (counted, scale): (Vec<&Row>, f64) = match loose_here {
            None => (rows.iter().filter(|r| r.in_region).collect(), 1.0),
            Some(_) => {
                let tf = transfer_factor(&rows, &name)?;
                transfer = Some(tf);
                (rows.iter().filter(|r| r.in_loose).collect(), tf.value)
            }
        };
        let passing = thresholds
            .iter()
            .map(|&t| {
                scale
                    * counted
                        .iter()
                        .filter(|r| r.score > t)
                        // A fold from +0: an empty `sum` of f64 is −0, printed as "-0.0".
                        .fold(0.0, |sum, r| sum + r.weight)
            })
            .collect();
        scans.push(ProcessScan {
            name,
            is_signal,
            passing,
        });
    }
    if let Some(l) = &request.loose {
        if transfer.is_none() {
            return Err(YieldsError::Result(format!(
                "the loose window is for process '{}', which has no event in the selection",
                l.process
            )));
        }
    }
    let counts: Vec<ProcessCounts> = scans
        .iter()
        .map(|p| ProcessCounts {
            name: &p.name,
            is_signal: p.is_signal,
            passing: &p.passing,
        })
        .collect();
    let points = scan_working_points(&thresholds, &counts, request.rel_unc_background)?;
    let best = best_working_point(&points, request.min_background);
    Ok(ScanResult {
        thresholds,
        processes: scans,
        points,
        best,
        transfer,
    })
}

/// The query of a scan: each event of the selection in the region or the loose window, with
/// its process, score, weight and which of the two it is in.
fn scan_query(request: &ScanRequest) -> String {
    let loose = request
        .loose
        .as_ref()
        .map_or("FALSE".to_string(), |l| format!("({})", l.window));
    let selection = request
        .selection
        .as_ref()
        .map_or(String::new(), |s| format!("({s}) AND "));
    format!(
        "SELECT process, is_signal, CAST({score} AS DOUBLE) AS score, CAST(weight AS DOUBLE) AS weight, \
         COALESCE({region}, FALSE) AS in_region, COALESCE({loose}, FALSE) AS in_loose \
         FROM {table} WHERE {selection}(COALESCE({region}, FALSE) OR COALESCE({loose}, FALSE))",
        score = request.score,
        region = request.region,
        table = request.table,
    )
}

/// The query's rows grouped by process: (name, is_signal, rows), signal first, then by name.
fn rows_by_process(result: &QueryResult) -> Result<Vec<(String, bool, Vec<Row>)>> {
    let mut processes: Vec<(String, bool, Vec<Row>)> = Vec::new();
    for_each_row(result, |process, is_signal, row| {
        match processes.iter_mut().find(|p| p.0 == process) {
            Some(p) => p.2.push(row),
            None => processes.push((process.to_string(), is_signal, vec![row])),
        }
        Ok(())
    })?;
    // Rows arrive in no fixed order: sorted, every run reads the same.
    processes.sort_by(|a, b| b.1.cmp(&a.1).then_with(|| a.0.cmp(&b.0)));
    Ok(processes)
}

/// Draws the scan: yields per process and the summed s and b (top, log), and Z_A (bottom)
/// against 1 − threshold on a log axis, with the optimum marked.
pub fn plot_scan(path: &std::path::Path, result: &ScanResult) -> Result<()> {
    let x = |t: f64| 1.0 - t;
    let curve = |name: &str, values: &[f64]| Series {
        name: name.to_string(),
        points: result
            .thresholds
            .iter()
            .zip(values)
            .map(|(&t, &v)| (x(t), v))
            .collect(),
        band: Vec::new(),
    };
    let mut yields: Vec<Series> = result
        .processes
        .iter()
        .map(|p| curve(&p.name, &p.passing))
        .collect();
    let s: Vec<f64> = result.points.iter().map(|p| p.signal).collect();
    let b: Vec<f64> = result.points.iter().map(|p| p.background).collect();
    yields.push(curve("s (all signal)", &s));
    yields.push(curve("b (all background)", &b));
    let z: Vec<(f64, f64)> = result
        .points
        .iter()
        .filter_map(|p| Some((x(p.threshold), p.significance?)))
        .collect();
    let markers: Vec<Marker> = result
        .best
        .iter()
        .map(|best| Marker::Vertical {
            x: x(best.threshold),
            label: format!(" best: > {}", best.threshold),
        })
        .collect();
    let x_axis = Axis::log("1 − threshold");
    let panels = [
        LineChart {
            title: "yields in the signal region passing the threshold".into(),
            x: x_axis.clone(),
            y: Axis::log("events"),
            series: yields,
            markers: markers.clone(),
        },
        LineChart {
            title: "Asimov significance".into(),
            x: x_axis,
            y: Axis::linear("Z_A"),
            series: vec![Series {
                name: "Z_A".into(),
                points: z,
                band: Vec::new(),
            }],
            markers,
        },
    ];
    line_chart(path, &panels).map_err(|e| YieldsError::Output(e.to_string()))
}

/// TF = Σw(region) / Σw(loose), the uncertainty binomial in the effective counts.
fn transfer_factor(rows: &[Row], process: &str) -> Result<TransferFactor> {
    let sums = |pick: &dyn Fn(&Row) -> bool| {
        rows.iter()
            .filter(|r| pick(r))
            .fold((0.0, 0.0), |(w, w2), r| {
                (w + r.weight, w2 + r.weight * r.weight)
            })
    };
    let (tight, _) = sums(&|r| r.in_region && r.in_loose);
    let (all, all2) = sums(&|r| r.in_loose);
    if all <= 0.0 {
        return Err(YieldsError::Result(format!(
            "process '{process}' has no weight in the loose window"
        )));
    }
    if rows.iter().any(|r| r.in_region && !r.in_loose) {
        return Err(YieldsError::Result(format!(
            "process '{process}': the loose window does not contain the signal region"
        )));
    }
    let value = tight / all;
    let n_eff = all * all / all2;
    let uncertainty = (value * (1.0 - value) / n_eff).max(0.0).sqrt();
    Ok(TransferFactor { value, uncertainty })
}

/// Calls `f(process, is_signal, row)` for every row of the scan query's result.
fn for_each_row(
    result: &QueryResult,
    mut f: impl FnMut(&str, bool, Row) -> Result<()>,
) -> Result<()> {
    for batch in &result.batches {
        let column = |name: &str| {
            batch
                .column_by_name(name)
                .ok_or_else(|| YieldsError::Result(format!("scan query lost column {name}")))
        };
        let process = downcast::<StringArray>(column("process")?, "process")?;
        let is_signal = downcast::<BooleanArray>(column("is_signal")?, "is_signal")?;
        let score = downcast::<Float64Array>(column("score")?, "score")?;
        let weight = downcast::<Float64Array>(column("weight")?, "weight")?;
        let in_region = downcast::<BooleanArray>(column("in_region")?, "in_region")?;
        let in_loose = downcast::<BooleanArray>(column("in_loose")?, "in_loose")?;
        for i in 0..batch.num_rows() {
            let name = process.value(i);
            if score.is_null(i) || !score.value(i).is_finite() {
                return Err(YieldsError::Result(format!(
                    "process '{name}': an event has a null or non-finite score"
                )));
            }
            if weight.is_null(i) || !weight.value(i).is_finite() {
                return Err(YieldsError::Result(format!(
                    "process '{name}': an event has a null or non-finite weight"
                )));
            }
            f(
                name,
                is_signal.value(i),
                Row {
                    score: score.value(i),
                    weight: weight.value(i),
                    in_region: in_region.value(i),
                    in_loose: in_loose.value(i),
                },
            )?;
        }
    }
    Ok(())
}

/// `array` as `T`, or an error naming the column.
pub(crate) fn downcast<'a, T: 'static>(array: &'a dyn Array, name: &str) -> Result<&'a T> {
    array
        .as_any()
        .downcast_ref::<T>()
        .ok_or_else(|| YieldsError::Result(format!("column {name} has type {}", array.data_type())))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_scan_is_fine_near_one_and_holds_the_paper_point() {
        let t = default_thresholds();
        assert!(t.windows(2).all(|w| w[0] <= w[1]));
        assert_eq!(t[0], 0.0);
        assert!(t.contains(&PAPER_WORKING_POINT));
        assert!(t.iter().filter(|&&x| x > 0.999).count() > 40);
        assert!((t.last().unwrap() - (1.0 - 1e-6)).abs() < 1e-12);
    }

    #[test]
    fn transfer_factor_is_the_weighted_fraction() {
        let rows: Vec<Row> = (0..10)
            .map(|i| Row {
                score: 0.5,
                weight: 2.0,
                in_region: i < 3,
                in_loose: true,
            })
            .collect();
        let tf = transfer_factor(&rows, "qcd").unwrap();
        assert!((tf.value - 0.3).abs() < 1e-12);
        assert!((tf.uncertainty - (0.3f64 * 0.7 / 10.0).sqrt()).abs() < 1e-12);
    }
}
