//! `ScalarPtSum`: Σ_i |p⃗_T,i| over an event's particles, an upper bound on the HT of any jets
//! clustered from them.
//!
//! A jet's p⃗_T is the sum of its constituents', so |p⃗_T,jet| ≤ Σ |p⃗_T,i| over them, and jets
//! share no particles: whatever the algorithm, radius or grooming, the jets' HT cannot exceed
//! this sum. A `Cut` on it ahead of a clustering producer on a path is therefore lossless for a
//! later HT or jet-pT requirement, and spares the clustering on the events that cannot pass
//! (the boosted trigger's HT > 800 GeV needs the sum above 800 GeV).

use crate::transverse_momenta::TransverseMomenta;
use hh4b_framework::arrow::array::{ArrayRef, Float64Array};
use hh4b_framework::arrow::datatypes::DataType;
use hh4b_framework::{
    BuildContext, ColumnSpec, Configurable, EventBatch, ModuleError, Producer, ProductSpec,
};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// Parameters of [`ScalarPtSum`].
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ScalarPtSumParams {
    /// The particles' p_x (List<Float32>, GeV): the column the clustering reads.
    #[serde(default = "default_px")]
    pub px: String,
    /// The particles' p_y (List<Float32>, GeV), one per entry of `px`.
    #[serde(default = "default_py")]
    pub py: String,
}

fn default_px() -> String {
    "part_px".into()
}

fn default_py() -> String {
    "part_py".into()
}

/// Produces `sum` (Float64, GeV): Σ √(p_x² + p_y²) over the event's particles, in double
/// precision from the same momenta the clustering reads (0 for an event without particles).
#[derive(Debug)]
pub struct ScalarPtSum {
    momenta: TransverseMomenta,
}

impl Configurable for ScalarPtSum {
    const TYPE: &'static str = "ScalarPtSum";
    const SUMMARY: &'static str = "Scalar sum of the particles' pT, a bound on any jets' HT, for lossless cuts ahead of clustering (product: sum)";
    type Params = ScalarPtSumParams;

    fn build(p: ScalarPtSumParams, _ctx: &BuildContext) -> Result<Self, ModuleError> {
        let momenta = TransverseMomenta {
            px: p.px,
            py: p.py,
            objects: "particles",
        };
        Ok(ScalarPtSum { momenta })
    }
}

impl Producer for ScalarPtSum {
    fn consumes(&self) -> Vec<ColumnSpec> {
        self.momenta.consumes()
    }

    fn produces(&self) -> Vec<ProductSpec> {
        vec![ProductSpec::new("sum", DataType::Float64)]
    }

    fn produce(&self, events: &EventBatch) -> Result<Vec<ArrayRef>, ModuleError> {
        let sums: Vec<f64> = (self.momenta.per_event(events)?.into_iter())
            .map(|(x, y)| {
                let pt = |(&x, &y): (&f32, &f32)| f64::from(x).hypot(f64::from(y));
                x.iter().zip(y).map(pt).sum()
            })
            .collect();
        Ok(vec![Arc::new(Float64Array::from(sums))])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hh4b_framework::arrow::datatypes::Float64Type;
    use hh4b_framework::harness::{BatchBuilder, configure, produce};
    use hh4b_jets::{Algorithm, ClusterSequence, JetDefinition, PseudoJet};

    #[test]
    fn sums_the_transverse_momenta() {
        let m: ScalarPtSum = configure("").unwrap();
        let events = BatchBuilder::new(3)
            .list_f32("part_px", &[&[3.0, -6.0], &[], &[1.0]])
            .list_f32("part_py", &[&[4.0, 8.0], &[], &[0.0]])
            .build();
        let out = produce(&m, "pt_sum", &events).unwrap();
        assert_eq!(
            out.primitive::<Float64Type>("pt_sum.sum").unwrap(),
            &[15.0, 0.0, 1.0]
        );
    }

    #[test]
    fn bounds_the_ht_of_any_clustering() {
        // Particles scattered over the detector: jets of every radius have HT ≤ the sum.
        let particles: Vec<PseudoJet> = (0..60)
            .map(|k| {
                let k = f64::from(k);
                let (pt, rap, phi) = (5.0 + (k * 7.3) % 40.0, (k * 0.37) % 4.0 - 2.0, k * 1.1);
                PseudoJet::massless(pt, rap, phi)
            })
            .collect();
        let sum: f64 = particles.iter().map(PseudoJet::pt).sum();
        for (algorithm, radius) in [
            (Algorithm::AntiKt, 0.4),
            (Algorithm::AntiKt, 0.8),
            (Algorithm::CambridgeAachen, 1.5),
        ] {
            let definition = JetDefinition::new(algorithm, radius).unwrap();
            let sequence = ClusterSequence::new(&particles, &definition).unwrap();
            let ht: f64 = sequence
                .inclusive_jets(0.0)
                .into_iter()
                .map(|id| sequence.jet(id).pt())
                .sum();
            assert!(
                ht <= sum && ht > 0.5 * sum,
                "R = {radius}: HT {ht}, sum {sum}"
            );
        }
    }

    #[test]
    fn bad_momenta_name_the_event_and_column() {
        let m: ScalarPtSum = configure("").unwrap();
        let events = BatchBuilder::new(2)
            .list_f32("part_px", &[&[1.0], &[1.0, 2.0]])
            .list_f32("part_py", &[&[1.0], &[f32::NAN, 0.0]])
            .build();
        let err = produce(&m, "s", &events).unwrap_err().to_string();
        assert!(err.contains("part_py") && err.contains("finite"), "{err}");
        let short = BatchBuilder::new(1)
            .list_f32("part_px", &[&[1.0, 2.0]])
            .list_f32("part_py", &[&[1.0]])
            .build();
        let err = produce(&m, "s", &short).unwrap_err().to_string();
        assert!(
            err.contains("2 particles") && err.contains("has 1"),
            "{err}"
        );
    }
}
