//! Jets written by `modules/scripts/sophon_reference.py`, and events built from them with the
//! jet product contract of the clustering modules (`ak4.pt`, ..., `ak4.constituents`).
//!
//! Shared by the parity tests and the benchmark example (`#[path]`-included there).

use hh4b_framework::EventBatch;
use hh4b_framework::harness::BatchBuilder;
use hh4b_modules::btag::features::EventParticles;
use serde::Deserialize;
use std::path::Path;

/// The jet kinematics the script stored (the float32 sum of the constituents).
#[derive(Debug, Clone, Deserialize)]
pub struct JetKinematics {
    /// px.
    pub px: f32,
    /// py.
    pub py: f32,
    /// pz.
    pub pz: f32,
    /// Energy.
    pub energy: f32,
    /// pT.
    pub pt: f32,
    /// η.
    pub eta: f32,
    /// φ.
    pub phi: f32,
    /// Mass.
    pub mass: f32,
}

/// One jet of the file: raw constituents and, for the reference, what onnxruntime saw and gave.
#[derive(Debug, Clone, Deserialize)]
pub struct ReferenceJet {
    /// Jet kinematics.
    pub jet: JetKinematics,
    /// Constituent px.
    pub part_px: Vec<f32>,
    /// Constituent py.
    pub part_py: Vec<f32>,
    /// Constituent pz.
    pub part_pz: Vec<f32>,
    /// Constituent energy.
    pub part_energy: Vec<f32>,
    /// Constituent charge.
    pub part_charge: Vec<i32>,
    /// Constituent PDG id.
    pub part_pid: Vec<i32>,
    /// Transverse impact parameter.
    pub part_d0val: Vec<f32>,
    /// Its error.
    pub part_d0err: Vec<f32>,
    /// Longitudinal impact parameter.
    pub part_dzval: Vec<f32>,
    /// Its error.
    pub part_dzerr: Vec<f32>,
    /// Constituents fed to the model (positions in the lists above), hardest first.
    #[serde(default)]
    pub order: Vec<usize>,
    /// The 17 features, `[17][n]`.
    #[serde(default)]
    pub features: Vec<Vec<f32>>,
    /// The 4-vectors, `[4][n]`.
    #[serde(default)]
    pub vectors: Vec<Vec<f32>>,
    /// onnxruntime's 32 probabilities.
    #[serde(default)]
    pub probs: Vec<f32>,
}

impl ReferenceJet {
    /// The jet's particles as the feature builder reads them.
    pub fn particles(&self) -> EventParticles<'_> {
        EventParticles {
            px: &self.part_px,
            py: &self.part_py,
            pz: &self.part_pz,
            energy: &self.part_energy,
            charge: &self.part_charge,
            pid: &self.part_pid,
            d0val: &self.part_d0val,
            d0err: &self.part_d0err,
            dzval: &self.part_dzval,
            dzerr: &self.part_dzerr,
        }
    }
}

fn refs<T>(v: &[Vec<T>]) -> Vec<&[T]> {
    v.iter().map(|e| e.as_slice()).collect()
}

#[derive(Deserialize)]
struct Document {
    jets: Vec<ReferenceJet>,
}

/// Reads the jets of a file written by the script.
pub fn read_jets(path: &Path) -> Vec<ReferenceJet> {
    let text = std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    let doc: Document = serde_json::from_str(&text)
        .unwrap_or_else(|e| panic!("{} is not a jets file: {e}", path.display()));
    doc.jets
}

/// Events of `per_event` jets each, with the particle columns and the `ak4.*` jet products.
///
/// The particles of an event are its jets' constituents in reverse jet order, so that the
/// constituent indices are not simply increasing from 0 for every jet.
pub fn events(jets: &[ReferenceJet], per_event: usize) -> EventBatch {
    let groups: Vec<&[ReferenceJet]> = jets.chunks(per_event.max(1)).collect();
    let mut parts_f: [Vec<Vec<f32>>; 8] = Default::default();
    let mut parts_i: [Vec<Vec<i32>>; 2] = Default::default();
    let mut jet_f: [Vec<Vec<f32>>; 8] = Default::default();
    let mut n_const = Vec::new();
    let mut consts = Vec::new();
    for group in &groups {
        let mut start = vec![0usize; group.len()];
        let mut offset = 0;
        for (k, j) in group.iter().enumerate().rev() {
            start[k] = offset;
            offset += j.part_px.len();
        }
        let mut pf: [Vec<f32>; 8] = Default::default();
        let mut pi: [Vec<i32>; 2] = Default::default();
        for j in group.iter().rev() {
            let cols = [
                &j.part_px,
                &j.part_py,
                &j.part_pz,
                &j.part_energy,
                &j.part_d0val,
                &j.part_d0err,
                &j.part_dzval,
                &j.part_dzerr,
            ];
            for (dst, src) in pf.iter_mut().zip(cols) {
                dst.extend_from_slice(src);
            }
            pi[0].extend_from_slice(&j.part_charge);
            pi[1].extend_from_slice(&j.part_pid);
        }
        for (dst, src) in parts_f.iter_mut().zip(pf) {
            dst.push(src);
        }
        for (dst, src) in parts_i.iter_mut().zip(pi) {
            dst.push(src);
        }
        let kin =
            |f: fn(&JetKinematics) -> f32| group.iter().map(|j| f(&j.jet)).collect::<Vec<_>>();
        let values = [
            kin(|j| j.px),
            kin(|j| j.py),
            kin(|j| j.pz),
            kin(|j| j.energy),
            kin(|j| j.pt),
            kin(|j| j.eta),
            kin(|j| j.phi),
            kin(|j| j.mass),
        ];
        for (dst, src) in jet_f.iter_mut().zip(values) {
            dst.push(src);
        }
        n_const.push(
            group
                .iter()
                .map(|j| j.part_px.len() as i32)
                .collect::<Vec<_>>(),
        );
        consts.push(
            group
                .iter()
                .enumerate()
                .flat_map(|(k, j)| {
                    let s = start[k];
                    (0..j.part_px.len()).map(move |i| (s + i) as i32)
                })
                .collect::<Vec<_>>(),
        );
    }
    let mut b = BatchBuilder::new(groups.len());
    let pnames = hh4b_modules::btag::sophon_ak4::PARTICLE_F32;
    for (name, col) in pnames.iter().zip(&parts_f) {
        b = b.list_f32(name, &refs(col));
    }
    b = b.list_i32("part_charge", &refs(&parts_i[0]));
    b = b.list_i32("part_pid", &refs(&parts_i[1]));
    let jnames = ["px", "py", "pz", "energy", "pt", "eta", "phi", "mass"];
    for (name, col) in jnames.iter().zip(&jet_f) {
        b = b.list_f32(&format!("ak4.{name}"), &refs(col));
    }
    b = b.list_i32("ak4.n_constituents", &refs(&n_const));
    b = b.list_i32("ak4.constituents", &refs(&consts));
    b.build()
}
