//! `MassFit`: the per-event (m̂1, m̂2) estimate from a model's 136 (or 138) classifier scores:
//! the two-stage DCB fit of `hh4b_massfit` and the max-bin baseline, fitted in parallel.

use super::fit_settings::FitSettings;
use super::scores::score_rows;
use hh4b_framework::arrow::array::{ArrayRef, Float32Array, Float64Array, StringArray};
use hh4b_framework::arrow::datatypes::DataType;
use hh4b_framework::{
    BuildContext, ColumnSpec, ColumnType, Configurable, EventBatch, ModuleError, Producer,
    ProductSpec,
};
use hh4b_massfit::{FitConfig, FitStatus, Grid, discriminant, fit_scores};
use rayon::prelude::*;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// Parameters of [`MassFit`]: the scores column and the fit settings (every field of
/// `hh4b_massfit::FitConfig`, optional).
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
pub struct MassFitParams {
    /// Scores column: `FixedSizeList<Float32, 136|138>` or `List<Float32>`, the 136
    /// mass-class scores (optionally followed by QCD and other), e.g. `part.scores`.
    pub scores: String,
    /// The fit settings, flattened into these parameters.
    #[serde(flatten)]
    pub fit: FitSettings,
}

/// The status of an event whose scores are null (the event was not evaluated).
pub const MISSING_SCORES: &str = "missing_scores";

/// The `status` product's word for a fit status (the library's serde names).
pub fn status_name(status: FitStatus) -> &'static str {
    match status {
        FitStatus::Converged => "converged",
        FitStatus::MaxIterations => "max_iterations",
        FitStatus::FitFailed => "fit_failed",
        FitStatus::EmptyGrid => "empty_grid",
        FitStatus::InvalidScores => "invalid_scores",
    }
}

/// Fits each event's score grid. Products: `m1`, `m2` (Float32, GeV, m1 ≤ m2), `status`
/// (Utf8: converged, max_iterations, fit_failed, empty_grid, invalid_scores, or
/// missing_scores for a null row), `chi2` (Float64), `maxbin_m1`, `maxbin_m2` (Float32, GeV:
/// the max-bin baseline) and `d` (Float32: the sum of the 136 mass-class scores).
///
/// Bad scores give a fallback status with the max-bin estimate, never NaN; a null row gives
/// null numbers and the status `missing_scores`, so such events can be counted.
#[derive(Debug)]
pub struct MassFit {
    scores: String,
    config: FitConfig,
}

impl Configurable for MassFit {
    const TYPE: &'static str = "MassFit";
    const SUMMARY: &'static str = "Per-event (m1, m2) from classifier scores: two-stage DCB fit and max-bin (products: m1, m2, status, chi2, maxbin_m1, maxbin_m2, d)";
    type Params = MassFitParams;

    fn build(p: MassFitParams, _ctx: &BuildContext) -> Result<Self, ModuleError> {
        let config = p.fit.0;
        if config.start_sigmas.is_empty() || config.secondary_start_sigmas.is_empty() {
            return Err(ModuleError::config(
                "start_sigmas and secondary_start_sigmas need at least one width",
            ));
        }
        Ok(MassFit {
            scores: p.scores,
            config,
        })
    }
}

/// One event's products.
struct Estimate {
    m: (f32, f32),
    status: &'static str,
    chi2: f64,
    maxbin: (f32, f32),
    d: f32,
}

impl MassFit {
    fn estimate(&self, scores: &[f32]) -> Estimate {
        let fit = fit_scores(scores, &self.config);
        // A fallback already is the max-bin estimate (of the usable scores).
        let maxbin = match Grid::from_scores(scores) {
            Ok(grid) => grid.max_bin(),
            Err(_) => (fit.m1, fit.m2),
        };
        let d = discriminant(scores)
            .filter(|d| d.is_finite())
            .unwrap_or(0.0);
        Estimate {
            m: (fit.m1 as f32, fit.m2 as f32),
            status: status_name(fit.status),
            chi2: fit.chi2,
            maxbin: (maxbin.0 as f32, maxbin.1 as f32),
            d: d as f32,
        }
    }
}

impl Producer for MassFit {
    fn consumes(&self) -> Vec<ColumnSpec> {
        // Two list layouts are accepted; the type is checked when the first batch arrives.
        vec![ColumnSpec {
            name: self.scores.clone(),
            ty: ColumnType::Any,
        }]
    }

    fn produces(&self) -> Vec<ProductSpec> {
        let f32s = ["m1", "m2"].map(|n| ProductSpec::new(n, DataType::Float32));
        let mut out = f32s.to_vec();
        out.push(ProductSpec::new("status", DataType::Utf8));
        out.push(ProductSpec::new("chi2", DataType::Float64));
        for n in ["maxbin_m1", "maxbin_m2", "d"] {
            out.push(ProductSpec::new(n, DataType::Float32));
        }
        out
    }

    fn produce(&self, events: &EventBatch) -> Result<Vec<ArrayRef>, ModuleError> {
        let rows = score_rows(events, &self.scores)?;
        // An ordered collect: the result does not depend on how rayon splits the work.
        let fits: Vec<Option<Estimate>> = rows
            .par_iter()
            .map(|row| row.map(|s| self.estimate(s)))
            .collect();
        let f32s = |f: fn(&Estimate) -> f32| -> ArrayRef {
            Arc::new(
                fits.iter()
                    .map(|e| e.as_ref().map(f))
                    .collect::<Float32Array>(),
            )
        };
        let status: StringArray = fits
            .iter()
            .map(|e| Some(e.as_ref().map_or(MISSING_SCORES, |e| e.status)))
            .collect();
        let chi2: Float64Array = fits.iter().map(|e| e.as_ref().map(|e| e.chi2)).collect();
        Ok(vec![
            f32s(|e| e.m.0),
            f32s(|e| e.m.1),
            Arc::new(status),
            Arc::new(chi2),
            f32s(|e| e.maxbin.0),
            f32s(|e| e.maxbin.1),
            f32s(|e| e.d),
        ])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hh4b_framework::arrow::array::{Array, AsArray, FixedSizeListArray};
    use hh4b_framework::arrow::datatypes::{Field, Float32Type, Float64Type};
    use hh4b_framework::harness::{BatchBuilder, configure, produce};
    use hh4b_massfit::{GRID_SIZE, N_MASS_CLASSES, cell_centre};

    /// 136 scores of a round Gaussian peak at (m1, m2) (and its mirror) over a flat floor.
    fn peak_scores(m1: f64, m2: f64, sigma: f64) -> Vec<f32> {
        let mut out = Vec::with_capacity(N_MASS_CLASSES);
        for i in 0..GRID_SIZE {
            for j in i..GRID_SIZE {
                let (x, y) = (cell_centre(i), cell_centre(j));
                let g = |a: f64, b: f64| {
                    (-((x - a).powi(2) + (y - b).powi(2)) / (2.0 * sigma * sigma)).exp()
                };
                // An off-diagonal class covers the cell and its mirror.
                let classes = if i == j { 1.0 } else { 2.0 };
                out.push((classes * (1e-3 + g(m1, m2) + g(m2, m1))) as f32);
            }
        }
        out
    }

    #[test]
    fn fits_peaks_and_reports_fallbacks_and_nulls() {
        let fit: MassFit = configure("scores = 's'").unwrap();
        let good = peak_scores(123.0, 97.0, 12.0);
        let mut with_backgrounds = peak_scores(70.0, 150.0, 10.0);
        with_backgrounds.extend([0.5, 0.5]);
        let nan = vec![f32::NAN; 136];
        let zeros = vec![0.0; 136];
        let events = BatchBuilder::new(5)
            .list_f32("s", &[&good, &with_backgrounds, &nan, &zeros, &good[..10]])
            .build();
        let out = produce(&fit, "fit", &events).unwrap();
        let m1 = out.primitive::<Float32Type>("fit.m1").unwrap();
        let m2 = out.primitive::<Float32Type>("fit.m2").unwrap();
        assert!(
            (m1[0] - 97.0).abs() < 2.0 && (m2[0] - 123.0).abs() < 2.0,
            "{m1:?} {m2:?}"
        );
        assert!((m1[1] - 70.0).abs() < 2.0 && (m2[1] - 150.0).abs() < 2.0);
        assert!(m1.iter().zip(m2).all(|(a, b)| a.is_finite() && a <= b));
        let status = out.column("fit.status").unwrap().as_string::<i32>().clone();
        let words: Vec<&str> = (0..5).map(|i| status.value(i)).collect();
        assert_eq!(
            words,
            [
                "converged",
                "converged",
                "invalid_scores",
                "empty_grid",
                "invalid_scores"
            ]
        );
        let maxbin = out.primitive::<Float32Type>("fit.maxbin_m1").unwrap();
        assert_eq!(
            (
                maxbin[0],
                out.primitive::<Float32Type>("fit.maxbin_m2").unwrap()[0]
            ),
            (95.0, 125.0)
        );
        let d = out.primitive::<Float32Type>("fit.d").unwrap();
        assert!((d[1] - with_backgrounds[..136].iter().sum::<f32>()).abs() < 1e-3);
        assert!(out.primitive::<Float64Type>("fit.chi2").unwrap()[0] < 1e-3);
    }

    #[test]
    fn null_rows_give_null_numbers_and_a_countable_status() {
        let fit: MassFit = configure("scores = 's'\nstart_sigmas = [15.0]").unwrap();
        let field = Arc::new(Field::new("item", DataType::Float32, true));
        let mut values = peak_scores(125.0, 125.0, 10.0);
        values.extend(vec![0.0; 136]);
        let list = FixedSizeListArray::new(
            field,
            136,
            Arc::new(Float32Array::from(values)),
            Some(vec![true, false].into()),
        );
        let events = BatchBuilder::new(2).column("s", Arc::new(list)).build();
        let out = produce(&fit, "fit", &events).unwrap();
        let m1 = out.primitive_array::<Float32Type>("fit.m1").unwrap();
        assert!(m1.is_valid(0) && m1.is_null(1));
        assert!(
            out.primitive_array::<Float64Type>("fit.chi2")
                .unwrap()
                .is_null(1)
        );
        let status = out.column("fit.status").unwrap().as_string::<i32>().clone();
        assert_eq!(status.value(1), MISSING_SCORES);
    }

    #[test]
    fn results_do_not_depend_on_the_thread_count() {
        let fit: MassFit = configure("scores = 's'").unwrap();
        let scores: Vec<Vec<f32>> = (0..24)
            .map(|k| {
                peak_scores(
                    60.0 + 4.0 * k as f64,
                    150.0 - 2.0 * k as f64,
                    8.0 + k as f64 * 0.5,
                )
            })
            .collect();
        let refs: Vec<&[f32]> = scores.iter().map(Vec::as_slice).collect();
        let events = BatchBuilder::new(refs.len()).list_f32("s", &refs).build();
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let out = pool.install(|| produce(&fit, "fit", &events)).unwrap();
            out.primitive::<Float32Type>("fit.m1").unwrap().to_vec()
        };
        assert_eq!(run(1), run(3));
    }

    #[test]
    fn fit_settings_pass_through_and_are_checked() {
        let fit: MassFit =
            configure("scores = 's'\nstart_sigmas = [10.0]\nlm = { max_iterations = 50 }").unwrap();
        assert_eq!(fit.config.start_sigmas, [10.0]);
        assert_eq!(fit.config.lm.max_iterations, 50);
        assert_eq!(
            fit.config.mask_min_radius,
            FitConfig::default().mask_min_radius
        );
        assert_eq!(
            configure::<MassFit>("scores = 's'\nstart_sigma = [1.0]").unwrap_err(),
            ["unknown parameter 'start_sigma' (did you mean 'start_sigmas'?)"]
        );
        assert!(configure::<MassFit>("scores = 's'\nstart_sigmas = []").is_err());
        assert!(configure::<MassFit>("scores = 's'\nlm = { max_iter = 5 }").is_err());
    }

    #[test]
    fn a_scalar_scores_column_is_an_error_naming_it() {
        let fit: MassFit = configure("scores = 's'").unwrap();
        let events = BatchBuilder::new(1).f32("s", &[1.0]).build();
        let err = produce(&fit, "fit", &events).unwrap_err().to_string();
        assert!(err.contains("column 's' is Float32"), "{err}");
    }
}
