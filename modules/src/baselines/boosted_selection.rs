//! `BoostedSelection`: the boosted baseline's offline selection and event score (Supplementary
//! Material, "Boosted-channel strategy"): large-R jets with pT > 200 GeV, |η| < 2.5 and
//! soft-drop mass above 80 GeV; the two highest-pT of them are the Higgs candidates, and the
//! event score is D_bb(j1) + D_bb(j2).
//!
//! The paper's D_bb comes from the Sophon large-R tagger, which is not published. The stand-in
//! here uses the small-R b tags inside each large-R jet: D_bb = B_a · B_b, the two highest B
//! scores of the small-R jets within ΔR < R of the large-R axis (0 with fewer than two), i.e.
//! the chance that both subjets are b jets if the scores were independent probabilities.

use crate::trigger::selection::aligned;
use hh4b_framework::arrow::array::{ArrayRef, Float32Array, Int32Array};
use hh4b_framework::arrow::datatypes::{DataType, Float32Type};
use hh4b_framework::{
    BuildContext, ColumnSpec, Configurable, EventBatch, Jagged, ModuleError, Producer, ProductSpec,
    list_of,
};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::f32::consts::PI;
use std::sync::Arc;

fn default_pt_min() -> f64 {
    200.0
}

fn default_abs_eta_max() -> f64 {
    2.5
}

fn default_sd_mass_min() -> f64 {
    80.0
}

fn default_match_radius() -> f64 {
    0.8
}

/// Parameters of [`BoostedSelection`]; defaults are the paper's values.
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct BoostedSelectionParams {
    /// Large-R jets with soft drop: reads `{fatjets}.pt, eta, phi, sd_mass`.
    pub fatjets: String,
    /// Small-R jets whose b tags make the D_bb stand-in: reads `{jets}.eta, phi`.
    pub jets: String,
    /// Per-small-R-jet B score aligned with `jets` (untagged jets at or below 0 count as 0).
    pub score: String,
    /// Large-R jets count if pT > pt_min (GeV). The paper: 200.
    #[serde(default = "default_pt_min")]
    pub pt_min: f64,
    /// ... and |η| < abs_eta_max. The paper: 2.5.
    #[serde(default = "default_abs_eta_max")]
    pub abs_eta_max: f64,
    /// ... and soft-drop mass > sd_mass_min (GeV). The paper: 80.
    #[serde(default = "default_sd_mass_min")]
    pub sd_mass_min: f64,
    /// Small-R jets within this ΔR of a large-R jet are its subjets (its radius, 0.8).
    #[serde(default = "default_match_radius")]
    pub match_radius: f64,
}

/// Produces `n_selected` (Int32: large-R jets passing the selection) and, for events with at
/// least two, `m_sd1`, `m_sd2` (soft-drop masses of the two highest-pT ones), `d_bb1`,
/// `d_bb2` and `score` = d_bb1 + d_bb2; null for events with fewer than two.
#[derive(Debug)]
pub struct BoostedSelection {
    p: BoostedSelectionParams,
}

impl Configurable for BoostedSelection {
    const TYPE: &'static str = "BoostedSelection";
    const SUMMARY: &'static str = "Boosted baseline: two large-R jets (pT, |η|, soft-drop mass) and D_bb(j1) + D_bb(j2) (products: n_selected, m_sd1, m_sd2, d_bb1, d_bb2, score)";
    type Params = BoostedSelectionParams;

    fn build(p: BoostedSelectionParams, _ctx: &BuildContext) -> Result<Self, ModuleError> {
        let numbers = [p.pt_min, p.abs_eta_max, p.sd_mass_min, p.match_radius];
        if numbers.iter().any(|x| !x.is_finite()) || !(p.match_radius > 0.0) {
            return Err(ModuleError::config(
                "pt_min, abs_eta_max, sd_mass_min and match_radius must be numbers, match_radius positive",
            ));
        }
        Ok(BoostedSelection { p })
    }
}

impl BoostedSelection {
    fn fat(&self, k: &str) -> String {
        format!("{}.{k}", self.p.fatjets)
    }

    fn small(&self, k: &str) -> String {
        format!("{}.{k}", self.p.jets)
    }
}

/// ΔR² between two (η, φ) directions.
fn delta_r2(eta1: f32, phi1: f32, eta2: f32, phi2: f32) -> f32 {
    let mut dphi = (phi1 - phi2).abs();
    if dphi > PI {
        dphi = 2.0 * PI - dphi;
    }
    (eta1 - eta2).powi(2) + dphi * dphi
}

/// The D_bb stand-in of one large-R jet: the product of the two highest B scores (clamped at
/// 0) of the small-R jets within the radius.
fn d_bb(eta: f32, phi: f32, jets_eta: &[f32], jets_phi: &[f32], b: &[f32], radius: f32) -> f32 {
    let (mut first, mut second) = (0.0f32, 0.0f32);
    for ((&e, &p), &s) in jets_eta.iter().zip(jets_phi).zip(b) {
        if delta_r2(eta, phi, e, p) < radius * radius {
            let s = s.max(0.0);
            if s > first {
                (first, second) = (s, first);
            } else if s > second {
                second = s;
            }
        }
    }
    first * second
}

impl Producer for BoostedSelection {
    fn consumes(&self) -> Vec<ColumnSpec> {
        let f32_list = list_of(DataType::Float32);
        let mut c: Vec<ColumnSpec> = ["pt", "eta", "phi", "sd_mass"]
            .iter()
            .map(|k| ColumnSpec::exact(self.fat(k), f32_list.clone()))
            .collect();
        for k in ["eta", "phi"] {
            c.push(ColumnSpec::exact(self.small(k), f32_list.clone()));
        }
        c.push(ColumnSpec::exact(&self.p.score, f32_list));
        c
    }

    fn produces(&self) -> Vec<ProductSpec> {
        let mut out = vec![ProductSpec::new("n_selected", DataType::Int32)];
        for name in ["m_sd1", "m_sd2", "d_bb1", "d_bb2", "score"] {
            out.push(ProductSpec::new(name, DataType::Float32));
        }
        out
    }

    fn produce(&self, events: &EventBatch) -> Result<Vec<ArrayRef>, ModuleError> {
        let read = |name: String| -> Result<(Jagged<'_, f32>, String), ModuleError> {
            Ok((events.jagged::<Float32Type>(&name)?, name))
        };
        let [pt, eta, phi, sd] = ["pt", "eta", "phi", "sd_mass"].map(|k| read(self.fat(k)));
        let (pt, eta, phi, sd) = (pt?, eta?, phi?, sd?);
        let (jet_eta, jet_phi) = (read(self.small("eta"))?, read(self.small("phi"))?);
        let score = read(self.p.score.clone())?;
        let radius = self.p.match_radius as f32;
        let rows = events.num_rows();
        let mut n_selected = Vec::with_capacity(rows);
        let mut out: [Vec<Option<f32>>; 5] = std::array::from_fn(|_| Vec::with_capacity(rows));
        for row in 0..rows {
            let n_fat = pt.0.count(row);
            let [pt_r, eta_r, phi_r, sd_r] =
                [&pt, &eta, &phi, &sd].map(|(c, n)| aligned(c, n, row, n_fat));
            let (pt_r, eta_r, phi_r, sd_r) = (pt_r?, eta_r?, phi_r?, sd_r?);
            let n_jets = jet_eta.0.count(row);
            let small_eta = jet_eta.0.event(row);
            let small_phi = aligned(&jet_phi.0, &jet_phi.1, row, n_jets)?;
            let b = aligned(&score.0, &score.1, row, n_jets)?;
            if let Some(i) = (0..n_fat).find(|&i| {
                [pt_r[i], eta_r[i], phi_r[i], sd_r[i]]
                    .iter()
                    .any(|x| x.is_nan())
            }) {
                return Err(ModuleError::event(
                    row,
                    format!(
                        "large-R jet {i} of '{}' has a NaN in pt, eta, phi or sd_mass",
                        self.p.fatjets
                    ),
                ));
            }
            if let Some(i) = (0..n_jets).find(|&i| b[i].is_nan()) {
                return Err(ModuleError::event(
                    row,
                    format!("'{}' is NaN for jet {i}", self.p.score),
                ));
            }
            let mut selected: Vec<usize> = (0..n_fat)
                .filter(|&i| {
                    pt_r[i] as f64 > self.p.pt_min
                        && (eta_r[i].abs() as f64) < self.p.abs_eta_max
                        && sd_r[i] as f64 > self.p.sd_mass_min
                })
                .collect();
            selected.sort_by(|&a, &b| pt_r[b].total_cmp(&pt_r[a]));
            n_selected.push(selected.len() as i32);
            if selected.len() < 2 {
                out.iter_mut().for_each(|o| o.push(None));
                continue;
            }
            let (j1, j2) = (selected[0], selected[1]);
            let tag = |j: usize| d_bb(eta_r[j], phi_r[j], small_eta, small_phi, b, radius);
            let (d1, d2) = (tag(j1), tag(j2));
            for (o, x) in out.iter_mut().zip([sd_r[j1], sd_r[j2], d1, d2, d1 + d2]) {
                o.push(Some(x));
            }
        }
        let mut arrays: Vec<ArrayRef> = vec![Arc::new(Int32Array::from(n_selected))];
        arrays.extend(out.map(|o| Arc::new(Float32Array::from(o)) as ArrayRef));
        Ok(arrays)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hh4b_framework::arrow::array::Array;
    use hh4b_framework::arrow::datatypes::Int32Type;
    use hh4b_framework::harness::{BatchBuilder, configure, produce};

    /// One event: large-R jets as (pt, eta, phi, sd_mass), small-R jets as (eta, phi, B).
    fn event(fat: &[[f32; 4]], small: &[[f32; 3]]) -> EventBatch {
        let f = |k: usize| fat.iter().map(|j| j[k]).collect::<Vec<f32>>();
        let s = |k: usize| small.iter().map(|j| j[k]).collect::<Vec<f32>>();
        BatchBuilder::new(1)
            .list_f32("ak8.pt", &[&f(0)])
            .list_f32("ak8.eta", &[&f(1)])
            .list_f32("ak8.phi", &[&f(2)])
            .list_f32("ak8.sd_mass", &[&f(3)])
            .list_f32("ak4.eta", &[&s(0)])
            .list_f32("ak4.phi", &[&s(1)])
            .list_f32("tag.B", &[&s(2)])
            .build()
    }

    fn run(fat: &[[f32; 4]], small: &[[f32; 3]]) -> EventBatch {
        let m: BoostedSelection =
            configure("fatjets = 'ak8'\njets = 'ak4'\nscore = 'tag.B'").unwrap();
        produce(&m, "boost", &event(fat, small)).unwrap()
    }

    fn value(out: &EventBatch, name: &str) -> Option<f32> {
        let c = out.column(name).unwrap();
        let a = c.as_any().downcast_ref::<Float32Array>().unwrap();
        a.is_valid(0).then(|| a.value(0))
    }

    #[test]
    fn the_two_highest_pt_selected_jets_and_their_subjet_tags() {
        let fat = [
            [250.0, 0.0, 0.0, 120.0],  // j2 (second in pT among the selected)
            [400.0, 2.6, 1.0, 125.0],  // outside |η| < 2.5
            [300.0, 1.0, 3.0, 110.0],  // j1
            [500.0, -1.0, -2.0, 80.0], // soft-drop mass exactly at 80: fails
            [210.0, 0.5, -1.0, 90.0],  // third: not used
        ];
        let small = [
            [0.1, 0.2, 0.9],   // in j2
            [-0.2, -0.3, 0.5], // in j2
            [0.3, 0.1, 0.7],   // in j2, the second highest there
            [1.2, 3.1, 0.8],   // in j1
            [0.8, -3.1, 0.6],  // in j1 across φ = ±π (Δφ = 0.18)
            [1.0, 1.5, 0.99],  // far from both
        ];
        let out = run(&fat, &small);
        assert_eq!(
            out.primitive::<Int32Type>("boost.n_selected").unwrap(),
            &[3]
        );
        assert_eq!(value(&out, "boost.m_sd1"), Some(110.0));
        assert_eq!(value(&out, "boost.m_sd2"), Some(120.0));
        let (d1, d2) = (0.8f32 * 0.6, 0.9f32 * 0.7);
        assert_eq!(value(&out, "boost.d_bb1"), Some(d1));
        assert_eq!(value(&out, "boost.d_bb2"), Some(d2));
        assert_eq!(value(&out, "boost.score"), Some(d1 + d2));
    }

    #[test]
    fn one_selected_jet_gives_nulls_and_one_subjet_gives_zero() {
        let out = run(&[[300.0, 0.0, 0.0, 100.0], [190.0, 1.0, 1.0, 100.0]], &[]);
        assert_eq!(
            out.primitive::<Int32Type>("boost.n_selected").unwrap(),
            &[1]
        );
        assert_eq!(value(&out, "boost.score"), None);
        // Untagged small-R jets (score −1) count as 0.
        let fat = [[300.0, 0.0, 0.0, 100.0], [250.0, 2.0, 2.0, 100.0]];
        let out = run(&fat, &[[0.0, 0.1, 0.9], [0.1, 0.0, -1.0]]);
        assert_eq!(value(&out, "boost.d_bb1"), Some(0.0));
        assert_eq!(value(&out, "boost.score"), Some(0.0));
    }

    #[test]
    fn nan_inputs_name_the_event_and_jet() {
        let m: BoostedSelection =
            configure("fatjets = 'ak8'\njets = 'ak4'\nscore = 'tag.B'").unwrap();
        let e = produce(&m, "b", &event(&[[300.0, 0.0, f32::NAN, 100.0]], &[]))
            .unwrap_err()
            .to_string();
        assert!(e.contains("large-R jet 0 of 'ak8' has a NaN"), "{e}");
        let e = produce(&m, "b", &event(&[], &[[0.0, 0.0, f32::NAN]]))
            .unwrap_err()
            .to_string();
        assert!(e.contains("'tag.B' is NaN for jet 0"), "{e}");
    }

    #[test]
    fn bad_parameters_are_refused() {
        let e = configure::<BoostedSelection>(
            "fatjets = 'ak8'\njets = 'ak4'\nscore = 'b'\nmatch_radius = 0.0",
        )
        .unwrap_err();
        assert!(e[0].contains("match_radius positive"), "{e:?}");
    }
}
