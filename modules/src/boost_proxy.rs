//! `BoostProxy`: the event's Lorentz boost as the paper's validation measures it (S-appendix
//! "Validation: ggF HH versus QCD separation across various Lorentz boosts"): the largest
//! transverse momentum of any pair of the event's b hadrons, p_T^max(b-hadron pairs).
//!
//! The paper takes the pairs of "the four b hadrons" and keeps QCD events with exactly four;
//! an event with more (a g → bb̄ splitting beside HH → 4b) is given the pairs of its
//! `n_leading` highest-pT b hadrons, so that the proxy means the same for every process. The
//! count of all b hadrons is a product too, for the paper's selection of QCD with exactly four.

use crate::transverse_momenta::TransverseMomenta;
use hh4b_framework::arrow::array::{ArrayRef, Float32Array, Int32Array};
use hh4b_framework::arrow::datatypes::DataType;
use hh4b_framework::{
    BuildContext, ColumnSpec, Configurable, EventBatch, ModuleError, Producer, ProductSpec,
};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// Parameters of [`BoostProxy`].
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct BoostProxyParams {
    /// The b hadrons' p_x (List<Float32>, GeV); the toy's and the Delphes ntupler's name is
    /// the default.
    #[serde(default = "default_px")]
    pub px: String,
    /// The b hadrons' p_y (List<Float32>, GeV), one per entry of `px`.
    #[serde(default = "default_py")]
    pub py: String,
    /// How many of the highest-pT b hadrons form the pairs (the paper: 4); at least 2.
    #[serde(default = "default_n_leading")]
    pub n_leading: usize,
}

fn default_px() -> String {
    "gen_bhadron_px".into()
}

fn default_py() -> String {
    "gen_bhadron_py".into()
}

fn default_n_leading() -> usize {
    4
}

/// Produces `n_bhadrons` (Int32, all of the event's b hadrons) and `pt_max` (Float32, GeV:
/// the largest pT of a pair of its `n_leading` highest-pT b hadrons; null with fewer than two).
#[derive(Debug)]
pub struct BoostProxy {
    momenta: TransverseMomenta,
    n_leading: usize,
}

impl Configurable for BoostProxy {
    const TYPE: &'static str = "BoostProxy";
    const SUMMARY: &'static str = "The paper's Lorentz-boost proxy: the largest pT of a pair of the leading b hadrons (products: n_bhadrons, pt_max)";
    type Params = BoostProxyParams;

    fn build(p: BoostProxyParams, _ctx: &BuildContext) -> Result<Self, ModuleError> {
        if p.n_leading < 2 {
            return Err(ModuleError::config(format!(
                "n_leading = {}: a pair needs at least 2 b hadrons",
                p.n_leading
            )));
        }
        Ok(BoostProxy {
            momenta: TransverseMomenta {
                px: p.px,
                py: p.py,
                objects: "b hadrons",
            },
            n_leading: p.n_leading,
        })
    }
}

impl Producer for BoostProxy {
    fn consumes(&self) -> Vec<ColumnSpec> {
        self.momenta.consumes()
    }

    fn produces(&self) -> Vec<ProductSpec> {
        vec![
            ProductSpec::new("n_bhadrons", DataType::Int32),
            ProductSpec::new("pt_max", DataType::Float32),
        ]
    }

    fn produce(&self, events: &EventBatch) -> Result<Vec<ArrayRef>, ModuleError> {
        let momenta = self.momenta.per_event(events)?;
        let mut counts = Vec::with_capacity(momenta.len());
        let mut pt_max = Vec::with_capacity(momenta.len());
        for (x, y) in momenta {
            counts.push(x.len() as i32);
            pt_max.push(largest_pair_pt(x, y, self.n_leading));
        }
        Ok(vec![
            Arc::new(Int32Array::from(counts)),
            Arc::new(Float32Array::from(pt_max)),
        ])
    }
}

/// The largest |p⃗_T,i + p⃗_T,j| over the pairs of the `n_leading` highest-pT of the momenta
/// (`px`, `py`); `None` with fewer than two.
fn largest_pair_pt(px: &[f32], py: &[f32], n_leading: usize) -> Option<f32> {
    let mut hadrons: Vec<(f64, f64)> = px
        .iter()
        .zip(py)
        .map(|(&x, &y)| (f64::from(x), f64::from(y)))
        .collect();
    hadrons.sort_by(|a, b| b.0.hypot(b.1).total_cmp(&a.0.hypot(a.1)));
    hadrons.truncate(n_leading);
    let mut best: Option<f64> = None;
    for (i, a) in hadrons.iter().enumerate() {
        for b in &hadrons[i + 1..] {
            let pt = (a.0 + b.0).hypot(a.1 + b.1);
            best = Some(best.map_or(pt, |m| m.max(pt)));
        }
    }
    best.map(|pt| pt as f32)
}

#[cfg(test)]
mod tests {
    use super::*;
    use hh4b_framework::arrow::array::Array;
    use hh4b_framework::arrow::datatypes::Int32Type;
    use hh4b_framework::harness::{BatchBuilder, configure, produce};

    #[test]
    fn the_largest_pair_pt_of_the_leading_hadrons() {
        let m: BoostProxy = configure("").unwrap();
        // Event 0: (100, 0), (0, 50), (-30, 0), (0, -10): the largest pair is the first two,
        // |(100, 50)| = 111.80.
        // Event 1: the leading four at right angles, (100, 0), (0, 90), (-80, 0), (0, -70), best
        // pair |(100, 90)| = 134.54; the fifth, (60, 0), would make 160 with the first.
        // Event 2: one hadron, no pair. Event 3: none.
        let events = BatchBuilder::new(4)
            .list_f32(
                "gen_bhadron_px",
                &[
                    &[100.0, 0.0, -30.0, 0.0],
                    &[100.0, 0.0, -80.0, 0.0, 60.0],
                    &[50.0],
                    &[],
                ],
            )
            .list_f32(
                "gen_bhadron_py",
                &[
                    &[0.0, 50.0, 0.0, -10.0],
                    &[0.0, 90.0, 0.0, -70.0, 0.0],
                    &[0.0],
                    &[],
                ],
            )
            .build();
        let out = produce(&m, "boost", &events).unwrap();
        assert_eq!(
            out.primitive::<Int32Type>("boost.n_bhadrons").unwrap(),
            &[4, 5, 1, 0]
        );
        let pt = out.column("boost.pt_max").unwrap();
        let pt = pt.as_any().downcast_ref::<Float32Array>().unwrap();
        assert!((pt.value(0) - 100f32.hypot(50.0)).abs() < 1e-3);
        assert!((pt.value(1) - 100f32.hypot(90.0)).abs() < 1e-3);
        assert!(pt.is_null(2) && pt.is_null(3));
    }

    #[test]
    fn n_leading_limits_the_pairs() {
        // (100, 0), (-90, 0), (0, 80): the two leading ones are back to back, |(10, 0)| = 10;
        // with the third, (100, 0) + (0, 80) gives 128.06.
        let events = BatchBuilder::new(1)
            .list_f32("gen_bhadron_px", &[&[100.0, -90.0, 0.0]])
            .list_f32("gen_bhadron_py", &[&[0.0, 0.0, 80.0]])
            .build();
        for (params, want) in [("n_leading = 2", 10.0), ("", 100f32.hypot(80.0))] {
            let m: BoostProxy = configure(params).unwrap();
            let out = produce(&m, "boost", &events).unwrap();
            let pt = out.column("boost.pt_max").unwrap();
            let pt = pt.as_any().downcast_ref::<Float32Array>().unwrap();
            assert!(
                (pt.value(0) - want).abs() < 1e-3,
                "{params}: {}",
                pt.value(0)
            );
        }
        let e = configure::<BoostProxy>("n_leading = 1")
            .unwrap_err()
            .join("\n");
        assert!(e.contains("at least 2"), "{e}");
    }

    #[test]
    fn bad_momenta_name_the_event_and_entry() {
        let m: BoostProxy = configure("").unwrap();
        let events = BatchBuilder::new(2)
            .list_f32("gen_bhadron_px", &[&[1.0], &[1.0, 2.0]])
            .list_f32("gen_bhadron_py", &[&[1.0], &[1.0, f32::NAN]])
            .build();
        let e = produce(&m, "boost", &events).unwrap_err();
        assert_eq!(e.row(), Some(1));
        let e = e.to_string();
        assert!(
            e.contains("gen_bhadron_py[1]") && e.contains("finite"),
            "{e}"
        );
        let events = BatchBuilder::new(1)
            .list_f32("gen_bhadron_px", &[&[1.0, 2.0]])
            .list_f32("gen_bhadron_py", &[&[1.0]])
            .build();
        let e = produce(&m, "boost", &events).unwrap_err().to_string();
        assert!(e.contains("2 b hadrons") && e.contains("has 1"), "{e}");
    }
}
