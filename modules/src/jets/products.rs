//! The product columns of the clustering producers, one list entry per jet.
//!
//! A contract other modules rely on (b-tagging reads a jet's particles through it):
//! `px, py, pz, energy, pt, eta, phi, mass` (List<Float32>; η is the pseudorapidity, φ in
//! (−π, π] like `part_phi`), `n_constituents` (List<Int32>), `constituents` (List<Int32>: the
//! particle indices of all jets of the event concatenated in jet order, increasing within a
//! jet; jet k starts at the sum of the first k `n_constituents`), and when configured
//! `sd_mass`, `trimmed_mass` (List<Float32>) and `hadron_flavour` (List<Int32>).
//! Jets are sorted by decreasing pT.

use super::event::{EventJets, EventSpec};
use hh4b_framework::arrow::array::ArrayRef;
use hh4b_framework::arrow::datatypes::{DataType, Float32Type, Int32Type};
use hh4b_framework::{JaggedBuilder, ProductSpec, list_of};
use hh4b_jets::PseudoJet;

/// How a kinematic product is computed from the jet's four-momentum.
type Kinematic = fn(&PseudoJet) -> f64;

/// The per-jet kinematic products, in order, with how each is computed.
const KINEMATICS: [(&str, Kinematic); 8] = [
    ("px", |p| p.px),
    ("py", |p| p.py),
    ("pz", |p| p.pz),
    ("energy", |p| p.e),
    ("pt", PseudoJet::pt),
    ("eta", PseudoJet::eta),
    ("phi", PseudoJet::phi_std),
    ("mass", PseudoJet::m),
];

/// The declared products for this configuration.
pub(crate) fn specs(spec: &EventSpec) -> Vec<ProductSpec> {
    let f32_list = list_of(DataType::Float32);
    let i32_list = list_of(DataType::Int32);
    let mut out: Vec<ProductSpec> = KINEMATICS
        .iter()
        .map(|(name, _)| ProductSpec::new(*name, f32_list.clone()))
        .collect();
    out.push(ProductSpec::new("n_constituents", i32_list.clone()));
    out.push(ProductSpec::new("constituents", i32_list.clone()));
    if spec.soft_drop.is_some() {
        out.push(ProductSpec::new("sd_mass", f32_list.clone()));
    }
    if spec.trimming.is_some() {
        out.push(ProductSpec::new("trimmed_mass", f32_list));
    }
    if spec.hadron_flavour {
        out.push(ProductSpec::new("hadron_flavour", i32_list));
    }
    out
}

fn f32_column(events: &[EventJets], value: impl Fn(&EventJets) -> Vec<f32>) -> ArrayRef {
    let mut b = JaggedBuilder::<Float32Type>::default();
    events.iter().for_each(|e| b.push_event(&value(e)));
    b.finish()
}

fn i32_column(events: &[EventJets], value: impl Fn(&EventJets) -> &[i32]) -> ArrayRef {
    let mut b = JaggedBuilder::<Int32Type>::default();
    events.iter().for_each(|e| b.push_event(value(e)));
    b.finish()
}

/// The product arrays, in the order of [`specs`].
pub(crate) fn arrays(spec: &EventSpec, events: &[EventJets]) -> Vec<ArrayRef> {
    let mut out: Vec<ArrayRef> = KINEMATICS
        .iter()
        .map(|(_, f)| f32_column(events, |e| e.p4.iter().map(|p| f(p) as f32).collect()))
        .collect();
    out.push(i32_column(events, |e| &e.n_constituents));
    out.push(i32_column(events, |e| &e.constituents));
    let as_f32 = |v: &[f64]| v.iter().map(|&x| x as f32).collect::<Vec<f32>>();
    if spec.soft_drop.is_some() {
        out.push(f32_column(events, |e| as_f32(&e.sd_mass)));
    }
    if spec.trimming.is_some() {
        out.push(f32_column(events, |e| as_f32(&e.trimmed_mass)));
    }
    if spec.hadron_flavour {
        out.push(i32_column(events, |e| &e.hadron_flavour));
    }
    out
}
