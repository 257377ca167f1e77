//! `DiagonalCorrection`: the `apply` pass of the diagonal correction. Reads the JSON that
//! [`super::DiagonalCorrectionDerive`] wrote when the job is built and shifts each estimate
//! perpendicular to the diagonal, (m̂1 − δ, m̂2 + δ).

use crate::histograms::columns::finite_values;
use hh4b_framework::arrow::array::{ArrayRef, Float32Array};
use hh4b_framework::arrow::datatypes::DataType;
use hh4b_framework::{
    BuildContext, ColumnSpec, Configurable, EventBatch, ModuleError, Producer, ProductSpec,
};
use hh4b_massfit::Correction;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// Parameters of [`DiagonalCorrection`].
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct DiagonalCorrectionParams {
    /// The correction JSON written by `DiagonalCorrectionDerive` (an input file: relative to
    /// the config file, or `{workflow}/PASS/correction.json` in a workflow).
    #[schemars(extend("x-path" = true))]
    pub file: String,
    /// Event-tagger score D of each event (the same kind of D the correction was derived with).
    pub d: String,
    /// Estimated m̂1 (GeV).
    pub m1: String,
    /// Estimated m̂2 (GeV).
    pub m2: String,
}

/// Products: the corrected `m1`, `m2` (Float32, GeV; M = (m1 + m2)/2 unchanged). Nulls in
/// give nulls out.
#[derive(Debug)]
pub struct DiagonalCorrection {
    p: DiagonalCorrectionParams,
    correction: Correction,
}

impl Configurable for DiagonalCorrection {
    const TYPE: &'static str = "DiagonalCorrection";
    const SUMMARY: &'static str =
        "Applies a derived diagonal correction to (m1, m2) (products: m1, m2)";
    type Params = DiagonalCorrectionParams;

    fn build(p: DiagonalCorrectionParams, _ctx: &BuildContext) -> Result<Self, ModuleError> {
        let text = std::fs::read_to_string(&p.file).map_err(|e| {
            ModuleError::config(format!("cannot read correction file '{}': {e}", p.file))
        })?;
        let correction = Correction::from_json(&text).map_err(|e| {
            ModuleError::config(format!("correction file '{}' is not valid: {e}", p.file))
        })?;
        Ok(DiagonalCorrection { p, correction })
    }
}

impl Producer for DiagonalCorrection {
    fn consumes(&self) -> Vec<ColumnSpec> {
        [&self.p.d, &self.p.m1, &self.p.m2]
            .map(ColumnSpec::numeric)
            .to_vec()
    }

    fn produces(&self) -> Vec<ProductSpec> {
        ["m1", "m2"]
            .map(|n| ProductSpec::new(n, DataType::Float32))
            .to_vec()
    }

    fn produce(&self, events: &EventBatch) -> Result<Vec<ArrayRef>, ModuleError> {
        let d = finite_values(events, &self.p.d)?;
        let m1 = finite_values(events, &self.p.m1)?;
        let m2 = finite_values(events, &self.p.m2)?;
        let corrected: Vec<Option<(f64, f64)>> = (0..events.num_rows())
            .map(|i| Some(self.correction.apply(d[i]?, m1[i]?, m2[i]?)))
            .collect();
        let column = |pick: fn((f64, f64)) -> f64| -> ArrayRef {
            Arc::new(
                corrected
                    .iter()
                    .map(|c| c.map(|m| pick(m) as f32))
                    .collect::<Float32Array>(),
            )
        };
        Ok(vec![column(|m| m.0), column(|m| m.1)])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hh4b_framework::arrow::array::Array;
    use hh4b_framework::arrow::datatypes::Float32Type;
    use hh4b_framework::harness::{BatchBuilder, configure, produce};
    use hh4b_massfit::{CorrectionBinning, CorrectionBuilder, Grid};

    fn write(name: &str, text: &str) -> String {
        let path = std::env::temp_dir().join(format!("hh4b-{name}-{}.json", std::process::id()));
        std::fs::write(&path, text).unwrap();
        path.to_string_lossy().into_owned()
    }

    #[test]
    fn applies_the_file_and_keeps_nulls() {
        let mut b = CorrectionBuilder::new(CorrectionBinning::default()).unwrap();
        let flat = Grid::from_scores(&[1.0; 136]).unwrap();
        for k in 0..50 {
            b.fill(
                0.95,
                100.0 + k as f64 * 0.1,
                100.0 + k as f64 * 0.1,
                &flat,
                1.0,
            )
            .unwrap();
        }
        let file = write("apply", &b.build().to_json().unwrap());
        let corr: DiagonalCorrection =
            configure(&format!("file = '{file}'\nd = 'd'\nm1 = 'a'\nm2 = 'b'")).unwrap();
        let a = Arc::new(Float32Array::from(vec![Some(102.0), None]));
        let events = BatchBuilder::new(2)
            .f32("d", &[0.95, 0.95])
            .column("a", a)
            .f32("b", &[102.0, 102.0])
            .build();
        let out = produce(&corr, "corr", &events).unwrap();
        let m1 = out.primitive_array::<Float32Type>("corr.m1").unwrap();
        let m2 = out.primitive_array::<Float32Type>("corr.m2").unwrap();
        assert!(m1.is_null(1) && m2.is_null(1));
        assert!(
            m2.value(0) - m1.value(0) > 1.0,
            "{} {}",
            m1.value(0),
            m2.value(0)
        );
        assert!(((m1.value(0) + m2.value(0)) / 2.0 - 102.0).abs() < 1e-3);
        std::fs::remove_file(&file).unwrap();
    }

    #[test]
    fn a_missing_or_corrupt_file_is_a_build_error_naming_it() {
        let err =
            configure::<DiagonalCorrection>("file = 'nowhere.json'\nd = 'd'\nm1 = 'a'\nm2 = 'b'")
                .unwrap_err();
        assert!(
            err[0].contains("cannot read correction file 'nowhere.json'"),
            "{err:?}"
        );
        let file = write("corrupt", "{\"binning\": 3}");
        let err = configure::<DiagonalCorrection>(&format!(
            "file = '{file}'\nd = 'd'\nm1 = 'a'\nm2 = 'b'"
        ))
        .unwrap_err();
        assert!(
            err[0].contains(&format!("correction file '{file}' is not valid")),
            "{err:?}"
        );
        std::fs::remove_file(&file).unwrap();
    }
}
