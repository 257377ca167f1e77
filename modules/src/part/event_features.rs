//! `EventFeatures`: the event sums and relative particle variables of the paper's ntupler, for
//! inputs that lack them (the ParT data config reads them).
//!
//! From `part_px, part_py, part_pz, part_energy`: the summed 4-vector of all the event's
//! particles gives `pfcand_sum_pt`, `pfcand_sum_energy`, `pfcand_sum_eta`, `pfcand_sum_phi`
//! (Float32 per event); per particle, in input order: `part_eta`, `part_phi` and, relative to
//! the summed 4-vector, `part_deta = η − η_sum`, `part_dphi = φ − φ_sum` wrapped to (−π, π],
//! `part_dr = √(Δη² + Δφ²)` (MODELS.md). An event without particles gets zero sums.

use hh4b_framework::arrow::array::{ArrayRef, Float32Array};
use hh4b_framework::arrow::datatypes::{DataType, Float32Type};
use hh4b_framework::{
    BuildContext, ColumnSpec, Configurable, EventBatch, JaggedBuilder, ModuleError, Producer,
    ProductSpec, list_of,
};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// The per-event products, in order.
pub const EVENT_PRODUCTS: [&str; 4] = [
    "pfcand_sum_pt",
    "pfcand_sum_energy",
    "pfcand_sum_eta",
    "pfcand_sum_phi",
];
/// The per-particle products, in order.
pub const PARTICLE_PRODUCTS: [&str; 5] =
    ["part_eta", "part_phi", "part_deta", "part_dphi", "part_dr"];
const INPUTS: [&str; 4] = ["part_px", "part_py", "part_pz", "part_energy"];

/// Parameters of [`EventFeatures`] (none: it reads the particle 4-vectors).
#[derive(Debug, Clone, Default, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct EventFeaturesParams {}

/// Computes event sums and relative particle variables from the particle 4-vectors.
#[derive(Debug)]
pub struct EventFeatures;

impl Configurable for EventFeatures {
    const TYPE: &'static str = "EventFeatures";
    const SUMMARY: &'static str =
        "Event sums (pfcand_sum_pt/energy/eta/phi) and particle eta, phi, deta, dphi, dr";
    type Params = EventFeaturesParams;

    fn build(_p: EventFeaturesParams, _ctx: &BuildContext) -> Result<Self, ModuleError> {
        Ok(EventFeatures)
    }
}

/// Pseudorapidity and azimuth of a momentum (η = 0 along the beam, as the toy generator does).
fn eta_phi(px: f64, py: f64, pz: f64) -> (f64, f64) {
    let pt = px.hypot(py);
    let eta = if pt > 0.0 { (pz / pt).asinh() } else { 0.0 };
    (eta, py.atan2(px))
}

/// An azimuth difference wrapped to (−π, π].
fn wrap_phi(d: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    let d = d - TAU * (d / TAU).round();
    if d <= -PI { d + TAU } else { d }
}

impl Producer for EventFeatures {
    fn consumes(&self) -> Vec<ColumnSpec> {
        INPUTS
            .iter()
            .map(|n| ColumnSpec::exact(*n, list_of(DataType::Float32)))
            .collect()
    }

    fn produces(&self) -> Vec<ProductSpec> {
        let mut p: Vec<ProductSpec> = EVENT_PRODUCTS
            .iter()
            .map(|n| ProductSpec::new(*n, DataType::Float32))
            .collect();
        p.extend(
            PARTICLE_PRODUCTS
                .iter()
                .map(|n| ProductSpec::new(*n, list_of(DataType::Float32))),
        );
        p
    }

    fn produce(&self, events: &EventBatch) -> Result<Vec<ArrayRef>, ModuleError> {
        let columns = INPUTS
            .iter()
            .map(|n| events.jagged::<Float32Type>(n))
            .collect::<Result<Vec<_>, _>>()?;
        let rows = events.num_rows();
        let mut sums: [Vec<f32>; 4] = std::array::from_fn(|_| Vec::with_capacity(rows));
        let mut particles: [JaggedBuilder<Float32Type>; 5] =
            std::array::from_fn(|_| JaggedBuilder::with_capacity(rows, rows * 256));
        for row in 0..rows {
            let [px, py, pz, e] = [0, 1, 2, 3].map(|k| columns[k].event(row));
            if let Some(k) = (1..4).find(|&k| columns[k].event(row).len() != px.len()) {
                return Err(ModuleError::event(
                    row,
                    format!("'{}' and 'part_px' differ in length", INPUTS[k]),
                ));
            }
            let total = (0..px.len()).fold([0.0f64; 4], |s, i| {
                [
                    s[0] + px[i] as f64,
                    s[1] + py[i] as f64,
                    s[2] + pz[i] as f64,
                    s[3] + e[i] as f64,
                ]
            });
            let (sum_eta, sum_phi) = eta_phi(total[0], total[1], total[2]);
            for (out, v) in
                sums.iter_mut()
                    .zip([total[0].hypot(total[1]), total[3], sum_eta, sum_phi])
            {
                out.push(v as f32);
            }
            for i in 0..px.len() {
                let (eta, phi) = eta_phi(px[i] as f64, py[i] as f64, pz[i] as f64);
                let (deta, dphi) = (eta - sum_eta, wrap_phi(phi - sum_phi));
                for (b, v) in particles
                    .iter_mut()
                    .zip([eta, phi, deta, dphi, deta.hypot(dphi)])
                {
                    b.push(v as f32);
                }
            }
            particles.iter_mut().for_each(JaggedBuilder::end_event);
        }
        let mut out: Vec<ArrayRef> = sums
            .into_iter()
            .map(|v| Arc::new(Float32Array::from(v)) as ArrayRef)
            .collect();
        out.extend(particles.into_iter().map(JaggedBuilder::finish));
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hh4b_framework::harness::{BatchBuilder, configure, produce};

    #[test]
    fn sums_and_relative_variables_in_input_order() {
        let m: EventFeatures = configure("").unwrap();
        // Two back-to-back-ish particles and a third; then an empty event.
        let events = BatchBuilder::new(2)
            .list_f32("part_px", &[&[3.0, -1.0, 0.0], &[]])
            .list_f32("part_py", &[&[0.0, 0.0, 2.0], &[]])
            .list_f32("part_pz", &[&[4.0, 0.0, -2.0], &[]])
            .list_f32("part_energy", &[&[5.0, 1.0, 3.0], &[]])
            .build();
        let out = produce(&m, "f", &events).unwrap();
        let scalar = |n: &str| {
            out.primitive::<Float32Type>(&format!("f.{n}"))
                .unwrap()
                .to_vec()
        };
        let list = |n: &str| {
            out.jagged::<Float32Type>(&format!("f.{n}"))
                .unwrap()
                .event(0)
                .to_vec()
        };
        // Sum: (2, 2, 2, 9): pT = 2√2, η = asinh(2 / 2√2), φ = π/4.
        let sum_eta = (2.0f64 / 8f64.sqrt()).asinh();
        let close = |a: f32, b: f64| (a as f64 - b).abs() < 1e-6;
        assert!(close(scalar("pfcand_sum_pt")[0], 8f64.sqrt()));
        assert_eq!(scalar("pfcand_sum_energy"), vec![9.0, 0.0]);
        assert!(close(scalar("pfcand_sum_eta")[0], sum_eta));
        assert!(close(
            scalar("pfcand_sum_phi")[0],
            std::f64::consts::FRAC_PI_4
        ));
        let eta = list("part_eta");
        assert!(close(eta[0], (4.0f64 / 3.0).asinh()) && close(eta[1], 0.0));
        let dphi = list("part_dphi");
        let pi = std::f64::consts::PI;
        assert!(close(dphi[0], -pi / 4.0));
        assert!(close(dphi[1], 3.0 * pi / 4.0), "π − π/4, not wrapped");
        assert!(close(dphi[2], pi / 4.0));
        let (deta, dr) = (list("part_deta"), list("part_dr"));
        assert!(close(deta[1], -sum_eta));
        assert!(close(dr[2], (deta[2] as f64).hypot(dphi[2] as f64)));
        assert_eq!(out.jagged::<Float32Type>("f.part_dr").unwrap().count(1), 0);
    }

    #[test]
    fn mismatched_lists_name_the_column() {
        let m: EventFeatures = configure("").unwrap();
        let events = BatchBuilder::new(1)
            .list_f32("part_px", &[&[1.0]])
            .list_f32("part_py", &[&[1.0]])
            .list_f32("part_pz", &[&[]])
            .list_f32("part_energy", &[&[2.0]])
            .build();
        let err = produce(&m, "f", &events).unwrap_err().to_string();
        assert_eq!(err, "'part_pz' and 'part_px' differ in length");
    }
}
