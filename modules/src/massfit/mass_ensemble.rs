//! `MassEnsemble`: combines the per-model D and (m̂1, m̂2) of several models (paper, "Model
//! ensembling strategy"): D_ens is the mean, m̂_ens the midpoint of the two closest estimates.

use crate::histograms::columns::finite_values;
use hh4b_framework::arrow::array::{ArrayRef, Float32Array};
use hh4b_framework::arrow::datatypes::DataType;
use hh4b_framework::{
    BuildContext, ColumnSpec, Configurable, EventBatch, ModuleError, Producer, ProductSpec,
};
use hh4b_massfit::{ensemble_discriminant, ensemble_mass};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// Parameters of [`MassEnsemble`]: one entry per model, in the same order in the three lists.
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct MassEnsembleParams {
    /// Per-model discriminant columns, e.g. `["fit_a.d", "fit_b.d", "fit_c.d"]`.
    pub d: Vec<String>,
    /// Per-model m̂1 columns (GeV), e.g. `["fit_a.m1", "fit_b.m1", "fit_c.m1"]`.
    pub m1: Vec<String>,
    /// Per-model m̂2 columns (GeV), in the same order.
    pub m2: Vec<String>,
}

/// Products: `d` (mean of the models' D), `m1`, `m2` (midpoint of the two closest per-model
/// estimates, folded to m1 ≤ m2), all Float32. An event with any input null gets nulls.
#[derive(Debug)]
pub struct MassEnsemble {
    p: MassEnsembleParams,
}

impl Configurable for MassEnsemble {
    const TYPE: &'static str = "MassEnsemble";
    const SUMMARY: &'static str =
        "Ensemble of models: mean D, midpoint of the two closest (m1, m2) (products: d, m1, m2)";
    type Params = MassEnsembleParams;

    fn build(p: MassEnsembleParams, _ctx: &BuildContext) -> Result<Self, ModuleError> {
        if p.d.is_empty() || p.d.len() != p.m1.len() || p.d.len() != p.m2.len() {
            return Err(ModuleError::config(format!(
                "d, m1 and m2 need one column per model, the same number each (got {}, {}, {})",
                p.d.len(),
                p.m1.len(),
                p.m2.len()
            )));
        }
        Ok(MassEnsemble { p })
    }
}

impl Producer for MassEnsemble {
    fn consumes(&self) -> Vec<ColumnSpec> {
        let p = &self.p;
        p.d.iter()
            .chain(&p.m1)
            .chain(&p.m2)
            .map(ColumnSpec::numeric)
            .collect()
    }

    fn produces(&self) -> Vec<ProductSpec> {
        ["d", "m1", "m2"]
            .map(|n| ProductSpec::new(n, DataType::Float32))
            .to_vec()
    }

    fn produce(&self, events: &EventBatch) -> Result<Vec<ArrayRef>, ModuleError> {
        let read = |names: &[String]| -> Result<Vec<_>, ModuleError> {
            names.iter().map(|n| finite_values(events, n)).collect()
        };
        let (d, m1, m2) = (read(&self.p.d)?, read(&self.p.m1)?, read(&self.p.m2)?);
        let n = events.num_rows();
        let (mut out_d, mut out_m1, mut out_m2) = (
            Vec::with_capacity(n),
            Vec::with_capacity(n),
            Vec::with_capacity(n),
        );
        for row in 0..n {
            let ds: Option<Vec<f64>> = d.iter().map(|c| c[row]).collect();
            let points: Option<Vec<(f64, f64)>> = m1
                .iter()
                .zip(&m2)
                .map(|(a, b)| Some((a[row]?, b[row]?)))
                .collect();
            let d_ens = ds.and_then(|ds| ensemble_discriminant(&ds));
            let m_ens = points.and_then(|pts| ensemble_mass(&pts));
            let (d_ens, m_ens) = match (d_ens, m_ens) {
                (Some(d), Some(m)) => (Some(d as f32), Some(m)),
                _ => (None, None),
            };
            out_d.push(d_ens);
            out_m1.push(m_ens.map(|m| m.0 as f32));
            out_m2.push(m_ens.map(|m| m.1 as f32));
        }
        Ok([out_d, out_m1, out_m2]
            .map(|v| Arc::new(Float32Array::from(v)) as ArrayRef)
            .to_vec())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hh4b_framework::arrow::array::Array;
    use hh4b_framework::arrow::datatypes::Float32Type;
    use hh4b_framework::harness::{BatchBuilder, configure, produce};

    const PARAMS: &str =
        "d = ['a.d', 'b.d', 'c.d']\nm1 = ['a.m1', 'b.m1', 'c.m1']\nm2 = ['a.m2', 'b.m2', 'c.m2']";

    #[test]
    fn mean_d_and_midpoint_of_the_closest_pair() {
        let e: MassEnsemble = configure(PARAMS).unwrap();
        let events = BatchBuilder::new(2)
            .f32("a.d", &[0.2, 0.1])
            .f32("b.d", &[0.4, 0.1])
            .f64("c.d", &[0.9, 0.1])
            .f32("a.m1", &[120.0, 50.0])
            .f32("a.m2", &[130.0, 60.0])
            .f32("b.m1", &[60.0, 50.0])
            .f32("b.m2", &[180.0, 60.0])
            .f32("c.m1", &[124.0, 100.0])
            .f32("c.m2", &[126.0, 190.0])
            .build();
        let out = produce(&e, "ens", &events).unwrap();
        let d = out.primitive::<Float32Type>("ens.d").unwrap();
        assert!((d[0] - 0.5).abs() < 1e-6 && (d[1] - 0.1).abs() < 1e-6);
        assert_eq!(
            out.primitive::<Float32Type>("ens.m1").unwrap(),
            &[122.0, 50.0]
        );
        assert_eq!(
            out.primitive::<Float32Type>("ens.m2").unwrap(),
            &[128.0, 60.0]
        );
    }

    #[test]
    fn a_null_input_gives_nulls_and_mismatched_lists_are_refused() {
        let e: MassEnsemble = configure("d = ['a']\nm1 = ['x']\nm2 = ['y']").unwrap();
        let x = Arc::new(Float32Array::from(vec![Some(100.0), None]));
        let events = BatchBuilder::new(2)
            .f32("a", &[0.5, 0.5])
            .column("x", x)
            .f32("y", &[110.0, 110.0])
            .build();
        let out = produce(&e, "ens", &events).unwrap();
        let m1 = out.primitive_array::<Float32Type>("ens.m1").unwrap();
        assert!(m1.is_valid(0) && m1.is_null(1));
        assert!(
            out.primitive_array::<Float32Type>("ens.d")
                .unwrap()
                .is_null(1)
        );
        let err = configure::<MassEnsemble>("d = ['a', 'b']\nm1 = ['x']\nm2 = ['y']").unwrap_err();
        assert!(err[0].contains("one column per model"), "{err:?}");
    }
}
