//! The SophonAK4 inputs of one jet: 17 particle features, 4-vectors and the mask.
//!
//! As `../shared/reference/MODELS.md` lists them, in order (name: center, scale, clip ±5):
//! `part_pt_log` 1.7, 0.7; `part_e_log` 2.0, 0.7; `part_logptrel` −4.7, 0.7; `part_logerel`
//! −4.7, 0.7; `part_deltaR` 0.2, 4.0; then unscaled: charge, the five PID flags, tanh(d0),
//! d0err clipped to [0, 1], tanh(dz), dzerr clipped to [0, 1], Δη, Δφ. Vectors are the raw
//! px, py, pz, E; the mask is 1 per real particle.
//!
//! Constituent order: sorted by pT, hardest first, then the first `max_constituents` kept, as
//! the published Sophon helper (`jet-universe/sophon`, analyzers) and the JetClass-II training
//! data do. ParT itself has no positional input, so the order matters only through which
//! particles survive the truncation. Constituents with pT ≤ 0 or |η| > 5 are skipped, as the
//! helpers skip them; Δη = sign(η_jet)·(η − η_jet) with sign = +1 only for η_jet > 0 (the
//! helper's `jet->Eta > 0 ? 1 : -1`); Δφ is wrapped to (−π, π]. Computed in f64 from the f32
//! columns, stored as f32.

use hh4b_onnx::SequenceItem;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Number of particle features of SophonAK4.
pub const N_FEATURES: usize = 17;

/// (center, scale) of the five transformed features; each is then clipped to ±5.
const TRANSFORMED: [(f64, f64); 5] = [(1.7, 0.7), (2.0, 0.7), (-4.7, 0.7), (-4.7, 0.7), (0.2, 4.0)];

/// The jet axis and normalisation the features are relative to.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JetAxis {
    /// Jet pT (GeV).
    pub pt: f32,
    /// Jet pseudorapidity.
    pub eta: f32,
    /// Jet azimuth.
    pub phi: f32,
    /// Jet energy (GeV).
    pub energy: f32,
}

/// The particle columns of one event, as slices of equal length.
#[derive(Debug, Clone, Copy)]
pub struct EventParticles<'a> {
    /// `part_px`.
    pub px: &'a [f32],
    /// `part_py`.
    pub py: &'a [f32],
    /// `part_pz`.
    pub pz: &'a [f32],
    /// `part_energy`.
    pub energy: &'a [f32],
    /// `part_charge`.
    pub charge: &'a [i32],
    /// `part_pid`.
    pub pid: &'a [i32],
    /// `part_d0val`.
    pub d0val: &'a [f32],
    /// `part_d0err`.
    pub d0err: &'a [f32],
    /// `part_dzval`.
    pub dzval: &'a [f32],
    /// `part_dzerr`.
    pub dzerr: &'a [f32],
}

impl EventParticles<'_> {
    /// Number of particles (of `part_px`; [`EventParticles::check`] checks the others).
    pub fn len(&self) -> usize {
        self.px.len()
    }

    /// Whether the event has no particles.
    pub fn is_empty(&self) -> bool {
        self.px.is_empty()
    }

    /// The name of the first column whose length differs from `part_px`'s, if any.
    pub fn check(&self) -> Result<(), &'static str> {
        let n = self.px.len();
        let lens = [
            ("part_py", self.py.len()),
            ("part_pz", self.pz.len()),
            ("part_energy", self.energy.len()),
            ("part_charge", self.charge.len()),
            ("part_pid", self.pid.len()),
            ("part_d0val", self.d0val.len()),
            ("part_d0err", self.d0err.len()),
            ("part_dzval", self.dzval.len()),
            ("part_dzerr", self.dzerr.len()),
        ];
        match lens.iter().find(|(_, l)| *l != n) {
            Some((name, _)) => Err(name),
            None => Ok(()),
        }
    }
}

/// Wraps an angle difference to (−π, π].
pub fn wrap_phi(x: f64) -> f64 {
    let mut d = x % (2.0 * PI);
    if d > PI {
        d -= 2.0 * PI;
    } else if d <= -PI {
        d += 2.0 * PI;
    }
    d
}

/// How a jet's constituents are ordered before they are cut to the model's maximum.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum ConstituentOrder {
    /// Hardest first, as the published helper feeds clustered jets.
    #[default]
    Pt,
    /// As the jet lists them, as the paper's ntupler feeds Delphes' stored jets (NTUPLER.md
    /// §5: their `Constituents` in stored order, not sorted).
    Stored,
}

/// The constituents a jet feeds the model: valid ones, in `order`, at most `max`.
///
/// `constituents` are indices into the event's particles; the caller has checked the range.
pub fn ordered_constituents(
    parts: &EventParticles<'_>,
    constituents: &[usize],
    max: usize,
    order: ConstituentOrder,
) -> Vec<usize> {
    let mut kept: Vec<(usize, f64)> = constituents
        .iter()
        .filter_map(|&i| {
            let pt = (parts.px[i] as f64).hypot(parts.py[i] as f64);
            let eta = (parts.pz[i] as f64 / pt).asinh();
            (pt > 0.0 && eta.abs() <= 5.0 && parts.energy[i] > 0.0).then_some((i, pt))
        })
        .collect();
    if order == ConstituentOrder::Pt {
        // Stable: equal pT keeps the clustering's order, so the result is deterministic.
        kept.sort_by(|a, b| b.1.total_cmp(&a.1));
    }
    kept.truncate(max);
    kept.into_iter().map(|(i, _)| i).collect()
}

/// The model inputs of one jet from its ordered constituents (see [`ordered_constituents`]):
/// `[17, n]` features, `[4, n]` vectors and `[1, n]` mask; `None` when `order` is empty.
pub fn jet_inputs(
    parts: &EventParticles<'_>,
    jet: &JetAxis,
    order: &[usize],
) -> Option<SequenceItem> {
    let n = order.len();
    if n == 0 {
        return None;
    }
    let mut feats = vec![0.0f32; N_FEATURES * n];
    let mut vecs = vec![0.0f32; 4 * n];
    let (jpt, jeta, jphi, je) = (
        jet.pt as f64,
        jet.eta as f64,
        jet.phi as f64,
        jet.energy as f64,
    );
    let sign = if jeta > 0.0 { 1.0 } else { -1.0 };
    for (j, &i) in order.iter().enumerate() {
        let (px, py, pz, e) = (
            parts.px[i] as f64,
            parts.py[i] as f64,
            parts.pz[i] as f64,
            parts.energy[i] as f64,
        );
        let pt = px.hypot(py);
        let eta = (pz / pt).asinh();
        let deta = sign * (eta - jeta);
        let dphi = wrap_phi(py.atan2(px) - jphi);
        let raw = [
            pt.ln(),
            e.ln(),
            (pt / jpt).ln(),
            (e / je).ln(),
            deta.hypot(dphi),
        ];
        let mut row = [0.0f64; N_FEATURES];
        for (k, (x, (center, scale))) in raw.iter().zip(TRANSFORMED).enumerate() {
            row[k] = ((x - center) * scale).clamp(-5.0, 5.0);
        }
        let charge = parts.charge[i];
        let pid = parts.pid[i];
        let is_e = pid.abs() == 11;
        let is_mu = pid.abs() == 13;
        let is_photon = pid == 22;
        let flag = |b: bool| if b { 1.0 } else { 0.0 };
        row[5] = charge as f64;
        row[6] = flag(charge != 0 && !is_e && !is_mu);
        row[7] = flag(charge == 0 && !is_photon);
        row[8] = flag(is_photon);
        row[9] = flag(is_e);
        row[10] = flag(is_mu);
        row[11] = (parts.d0val[i] as f64).tanh();
        row[12] = (parts.d0err[i] as f64).clamp(0.0, 1.0);
        row[13] = (parts.dzval[i] as f64).tanh();
        row[14] = (parts.dzerr[i] as f64).clamp(0.0, 1.0);
        row[15] = deta;
        row[16] = dphi;
        for (k, v) in row.iter().enumerate() {
            feats[k * n + j] = *v as f32;
        }
        for (k, v) in [px, py, pz, e].iter().enumerate() {
            vecs[k * n + j] = *v as f32;
        }
    }
    Some(SequenceItem {
        len: n,
        inputs: vec![feats, vecs, vec![1.0; n]],
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn one_particle<'a>(
        px: &'a [f32],
        py: &'a [f32],
        pz: &'a [f32],
        e: &'a [f32],
        q: &'a [i32],
        pid: &'a [i32],
        d: &'a [f32],
    ) -> EventParticles<'a> {
        EventParticles {
            px,
            py,
            pz,
            energy: e,
            charge: q,
            pid,
            d0val: d,
            d0err: d,
            dzval: d,
            dzerr: d,
        }
    }

    #[test]
    fn features_of_a_hand_computed_particle() {
        // A charged pion with pT = 10 at η = 0, φ = 0 in a jet at η = −0.5, φ = 0.1.
        let (px, py, pz, e) = ([10.0f32], [0.0f32], [0.0f32], [10.001f32]);
        let d = [2.0f32];
        let parts = one_particle(&px, &py, &pz, &e, &[1], &[211], &d);
        let jet = JetAxis {
            pt: 100.0,
            eta: -0.5,
            phi: 0.1,
            energy: 200.0,
        };
        let item = jet_inputs(&parts, &jet, &[0]).unwrap();
        let f = &item.inputs[0];
        let close = |a: f32, b: f64| assert!((a as f64 - b).abs() < 1e-5, "{a} vs {b}");
        close(f[0], (10f64.ln() - 1.7) * 0.7);
        close(f[1], ((10.001f32 as f64).ln() - 2.0) * 0.7);
        close(f[2], ((0.1f64).ln() + 4.7) * 0.7);
        close(f[3], (((10.001f32 as f64) / 200.0).ln() + 4.7) * 0.7);
        let dr = (0.5f64).hypot(0.1);
        close(f[4], ((dr - 0.2) * 4.0).clamp(-5.0, 5.0));
        assert_eq!(&f[5..11], &[1.0, 1.0, 0.0, 0.0, 0.0, 0.0]);
        close(f[11], 2f64.tanh());
        assert_eq!(f[12], 1.0, "d0err clipped to 1");
        assert_eq!(f[14], 1.0, "dzerr clipped to 1");
        close(f[15], -0.5);
        close(f[16], -0.1);
        assert_eq!(item.inputs[1], vec![10.0, 0.0, 0.0, 10.001]);
        assert_eq!(item.inputs[2], vec![1.0]);
    }

    #[test]
    fn pid_flags_and_clips() {
        let px = [1.0f32; 5];
        let zero = [0.0f32; 5];
        let e = [1.0f32; 5];
        let q = [-1, 1, 0, 0, 0];
        let pid = [11, -13, 22, 130, 2112];
        let d = [0.0f32; 5];
        let parts = one_particle(&px, &zero, &zero, &e, &q, &pid, &d);
        let jet = JetAxis {
            pt: 5.0,
            eta: 0.0,
            phi: 0.0,
            energy: 5.0,
        };
        let item = jet_inputs(&parts, &jet, &[0, 1, 2, 3, 4]).unwrap();
        let f = &item.inputs[0];
        let row = |k: usize| &f[k * 5..(k + 1) * 5];
        assert_eq!(row(6), &[0.0, 0.0, 0.0, 0.0, 0.0], "charged hadron");
        assert_eq!(row(7), &[0.0, 0.0, 0.0, 1.0, 1.0], "neutral hadron");
        assert_eq!(row(8), &[0.0, 0.0, 1.0, 0.0, 0.0], "photon");
        assert_eq!(row(9), &[1.0, 0.0, 0.0, 0.0, 0.0], "electron");
        assert_eq!(row(10), &[0.0, 1.0, 0.0, 0.0, 0.0], "muon");
    }

    #[test]
    fn ordering_sorts_by_pt_truncates_and_skips_invalid() {
        let px = [1.0f32, 5.0, 0.0, 3.0, 2.0];
        let zero = [0.0f32; 5];
        let e = [1.0f32, 5.0, 1.0, 3.0, 2.0];
        let q = [0; 5];
        let parts = one_particle(&px, &zero, &zero, &e, &q, &q, &zero);
        assert_eq!(
            ordered_constituents(&parts, &[0, 1, 2, 3, 4], 3, ConstituentOrder::Pt),
            vec![1, 3, 4]
        );
        assert_eq!(
            ordered_constituents(&parts, &[2], 3, ConstituentOrder::Pt),
            Vec::<usize>::new()
        );
        // In the jet's own order: the first three valid ones as listed (2 has no pT).
        assert_eq!(
            ordered_constituents(&parts, &[4, 2, 0, 3, 1], 3, ConstituentOrder::Stored),
            vec![4, 0, 3]
        );
        let jet = JetAxis {
            pt: 1.0,
            eta: 0.0,
            phi: 0.0,
            energy: 1.0,
        };
        assert!(jet_inputs(&parts, &jet, &[]).is_none());
    }

    #[test]
    fn phi_wraps_to_the_half_open_interval() {
        assert!((wrap_phi(3.0 * PI / 2.0) + PI / 2.0).abs() < 1e-12);
        assert!((wrap_phi(-3.0 * PI / 2.0) - PI / 2.0).abs() < 1e-12);
        assert_eq!(wrap_phi(-PI), PI);
        assert_eq!(wrap_phi(PI), PI);
        assert!((wrap_phi(6.2) - (6.2 - 2.0 * PI)).abs() < 1e-12);
    }
}
