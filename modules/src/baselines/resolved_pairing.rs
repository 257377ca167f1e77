//! `ResolvedPairing`: the cut-based resolved baseline's Higgs reconstruction (Supplementary
//! Material, "Resolved-channel strategy"): the four selected jets with the highest B scores
//! above the medium working point, paired into two Higgs candidates by the smallest diagonal
//! distance d_HH = |m_H1 − α m_H2| / √(1 + α²); when the two smallest distances are closer
//! than 30 GeV, the pairing whose leading Higgs candidate has the larger pT in the di-Higgs
//! rest frame wins.

use crate::trigger::selection::{
    JetSelection, aligned, default_jet_abs_eta_max, default_jet_pt_min,
};
use hh4b_framework::arrow::array::{ArrayRef, Float32Array, Int32Array};
use hh4b_framework::arrow::datatypes::{DataType, Float32Type};
use hh4b_framework::{
    BuildContext, ColumnSpec, Configurable, EventBatch, Jagged, ModuleError, Producer, ProductSpec,
    list_of,
};
use hh4b_jets::PseudoJet;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// The medium SophonAK4 working point, ε_light = 1% (same section).
fn default_score_min() -> f64 {
    0.187
}

/// α = 1.04 for the slight asymmetry of the reconstructed masses (same section).
fn default_alpha() -> f64 {
    1.04
}

/// Pairings closer than this in d_HH are decided by the leading candidate's pT (same section).
fn default_tie_window() -> f64 {
    30.0
}

/// Parameters of [`ResolvedPairing`]; defaults are the paper's values.
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ResolvedPairingParams {
    /// Jet collection: the label of a clustering producer (reads `{jets}.pt, eta, px, py, pz,
    /// energy`).
    pub jets: String,
    /// Per-jet B score (List<Float32>) aligned with the jets, e.g. `sophon.prob_b`.
    pub score: String,
    /// Jets count if pT > jet_pt_min (GeV). The paper: 30.
    #[serde(default = "default_jet_pt_min")]
    pub jet_pt_min: f64,
    /// Jets count if |η| < jet_abs_eta_max. The paper: 2.5.
    #[serde(default = "default_jet_abs_eta_max")]
    pub jet_abs_eta_max: f64,
    /// A jet is b-tagged if its score is above this. The paper: 0.187 (medium).
    #[serde(default = "default_score_min")]
    pub score_min: f64,
    /// α of d_HH. The paper: 1.04.
    #[serde(default = "default_alpha")]
    pub alpha: f64,
    /// Tie window on d_HH (GeV). The paper: 30.
    #[serde(default = "default_tie_window")]
    pub tie_window: f64,
}

/// Produces `n_tagged` (Int32: selected jets with B > score_min) and, for events with at
/// least four, `m1`, `m2` (the candidates' masses, H1 the one with the larger pT), `d_hh`
/// and `b_sum` (the four B scores summed: the event score of the baseline's ROC curve);
/// these are null for events with fewer than four tags.
#[derive(Debug)]
pub struct ResolvedPairing {
    p: ResolvedPairingParams,
    selection: JetSelection,
}

impl Configurable for ResolvedPairing {
    const TYPE: &'static str = "ResolvedPairing";
    const SUMMARY: &'static str = "Resolved baseline: four highest-B tagged jets paired by d_HH (products: n_tagged, m1, m2, d_hh, b_sum)";
    type Params = ResolvedPairingParams;

    fn build(p: ResolvedPairingParams, _ctx: &BuildContext) -> Result<Self, ModuleError> {
        let selection = JetSelection::new(&p.jets, p.jet_pt_min, p.jet_abs_eta_max)?;
        if !p.score_min.is_finite() || !(p.alpha > 0.0) || !(p.tie_window >= 0.0) {
            return Err(ModuleError::config(
                "score_min must be a number, alpha positive and tie_window non-negative",
            ));
        }
        Ok(ResolvedPairing { p, selection })
    }
}

/// The three ways to split four jets into two pairs.
const PAIRINGS: [[[usize; 2]; 2]; 3] = [[[0, 1], [2, 3]], [[0, 2], [1, 3]], [[0, 3], [1, 2]]];

/// One pairing's Higgs candidates, the larger-pT one first.
struct Candidates {
    h1: PseudoJet,
    h2: PseudoJet,
    d_hh: f64,
}

impl Candidates {
    fn new(a: PseudoJet, b: PseudoJet, alpha: f64) -> Self {
        let (h1, h2) = if a.pt() >= b.pt() { (a, b) } else { (b, a) };
        let d_hh = (h1.m() - alpha * h2.m()).abs() / (1.0 + alpha * alpha).sqrt();
        Candidates { h1, h2, d_hh }
    }

    /// The larger candidate pT in the di-Higgs rest frame (the two are back to back there).
    fn leading_pt_in_rest_frame(&self) -> f64 {
        let hh = self.h1.add(&self.h2);
        boosted_pt(&self.h1, &hh).max(boosted_pt(&self.h2, &hh))
    }
}

/// The pT of `p` in the rest frame of `frame`.
fn boosted_pt(p: &PseudoJet, frame: &PseudoJet) -> f64 {
    let b = [frame.px / frame.e, frame.py / frame.e, frame.pz / frame.e];
    let b2 = b[0] * b[0] + b[1] * b[1] + b[2] * b[2];
    if b2 <= 0.0 {
        return p.pt();
    }
    let gamma = 1.0 / (1.0 - b2).sqrt();
    let bp = b[0] * p.px + b[1] * p.py + b[2] * p.pz;
    let k = (gamma - 1.0) * bp / b2 - gamma * p.e;
    (p.px + k * b[0]).hypot(p.py + k * b[1])
}

/// The chosen pairing of four jets.
fn pair(jets: &[PseudoJet; 4], alpha: f64, tie_window: f64) -> Candidates {
    let mut options = PAIRINGS.map(|[a, b]| {
        Candidates::new(
            jets[a[0]].add(&jets[a[1]]),
            jets[b[0]].add(&jets[b[1]]),
            alpha,
        )
    });
    options.sort_by(|x, y| x.d_hh.total_cmp(&y.d_hh));
    let [first, second, _] = options;
    if second.d_hh - first.d_hh < tie_window
        && second.leading_pt_in_rest_frame() > first.leading_pt_in_rest_frame()
    {
        second
    } else {
        first
    }
}

/// The jet columns the four-vectors come from.
const FOUR_VECTOR: [&str; 4] = ["px", "py", "pz", "energy"];

impl Producer for ResolvedPairing {
    fn consumes(&self) -> Vec<ColumnSpec> {
        let mut c = self.selection.consumes();
        for k in FOUR_VECTOR {
            c.push(ColumnSpec::exact(
                format!("{}.{k}", self.p.jets),
                list_of(DataType::Float32),
            ));
        }
        c.push(ColumnSpec::exact(&self.p.score, list_of(DataType::Float32)));
        c
    }

    fn produces(&self) -> Vec<ProductSpec> {
        let mut out = vec![ProductSpec::new("n_tagged", DataType::Int32)];
        for name in ["m1", "m2", "d_hh", "b_sum"] {
            out.push(ProductSpec::new(name, DataType::Float32));
        }
        out
    }

    fn produce(&self, events: &EventBatch) -> Result<Vec<ArrayRef>, ModuleError> {
        let cols = self.selection.read(events)?;
        let scores = events.jagged::<Float32Type>(&self.p.score)?;
        let names = FOUR_VECTOR.map(|k| format!("{}.{k}", self.p.jets));
        let p4: Vec<Jagged<'_, f32>> = names
            .iter()
            .map(|n| events.jagged::<Float32Type>(n))
            .collect::<Result<_, _>>()?;
        let rows = events.num_rows();
        let mut n_tagged = Vec::with_capacity(rows);
        let mut out: [Vec<Option<f32>>; 4] = std::array::from_fn(|_| Vec::with_capacity(rows));
        for row in 0..rows {
            let n_jets = cols.n_jets(row);
            let s = aligned(&scores, &self.p.score, row, n_jets)?;
            let v: Vec<&[f32]> = p4
                .iter()
                .zip(&names)
                .map(|(c, n)| aligned(c, n, row, n_jets))
                .collect::<Result<_, _>>()?;
            let mut tagged: Vec<(usize, f32)> = Vec::new();
            for (i, _) in self.selection.select(&cols, row)? {
                if s[i].is_nan() {
                    return Err(ModuleError::event(
                        row,
                        format!("'{}' is NaN for jet {i}", self.p.score),
                    ));
                }
                if s[i] as f64 > self.p.score_min {
                    tagged.push((i, s[i]));
                }
            }
            n_tagged.push(tagged.len() as i32);
            if tagged.len() < 4 {
                out.iter_mut().for_each(|o| o.push(None));
                continue;
            }
            // Highest B first; equal scores keep the pT order of the selection.
            tagged.sort_by(|a, b| b.1.total_cmp(&a.1));
            let jets: [PseudoJet; 4] = std::array::from_fn(|k| {
                let i = tagged[k].0;
                PseudoJet::new(
                    v[0][i] as f64,
                    v[1][i] as f64,
                    v[2][i] as f64,
                    v[3][i] as f64,
                )
            });
            let c = pair(&jets, self.p.alpha, self.p.tie_window);
            let b_sum: f32 = tagged[..4].iter().map(|t| t.1).sum();
            for (o, x) in out
                .iter_mut()
                .zip([c.h1.m(), c.h2.m(), c.d_hh, b_sum as f64])
            {
                o.push(Some(x as f32));
            }
        }
        let mut arrays: Vec<ArrayRef> = vec![Arc::new(Int32Array::from(n_tagged))];
        arrays.extend(out.map(|o| Arc::new(Float32Array::from(o)) as ArrayRef));
        Ok(arrays)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hh4b_framework::arrow::array::Array;
    use hh4b_framework::harness::{BatchBuilder, configure, produce};

    /// A massless jet of transverse momentum `pt` at (η, φ), as the four columns.
    fn jet(pt: f32, eta: f32, phi: f32) -> [f32; 6] {
        let (px, py, pz) = (pt * phi.cos(), pt * phi.sin(), pt * eta.sinh());
        [pt, eta, px, py, pz, (px * px + py * py + pz * pz).sqrt()]
    }

    fn batch(events: &[(&[[f32; 6]], &[f32])]) -> EventBatch {
        let col = |k: usize| -> Vec<Vec<f32>> {
            events
                .iter()
                .map(|(j, _)| j.iter().map(|x| x[k]).collect())
                .collect()
        };
        let cols: Vec<Vec<Vec<f32>>> = (0..6).map(col).collect();
        let refs = |k: usize| -> Vec<&[f32]> { cols[k].iter().map(|v| v.as_slice()).collect() };
        let b: Vec<&[f32]> = events.iter().map(|(_, b)| *b).collect();
        let mut builder = BatchBuilder::new(events.len());
        for (k, name) in ["pt", "eta", "px", "py", "pz", "energy"].iter().enumerate() {
            builder = builder.list_f32(&format!("ak4.{name}"), &refs(k));
        }
        builder.list_f32("tag.B", &b).build()
    }

    fn pairing(extra: &str) -> ResolvedPairing {
        configure(&format!("jets = 'ak4'\nscore = 'tag.B'\n{extra}")).unwrap()
    }

    fn f32s(out: &EventBatch, name: &str) -> Vec<Option<f32>> {
        let c = out.column(name).unwrap();
        let a = c.as_any().downcast_ref::<Float32Array>().unwrap();
        (0..a.len())
            .map(|i| a.is_valid(i).then(|| a.value(i)))
            .collect()
    }

    #[test]
    fn fewer_than_four_tags_give_null_masses() {
        let jets = [
            jet(100.0, 0.0, 0.0),
            jet(80.0, 0.5, 2.0),
            jet(60.0, -0.5, 4.0),
            jet(50.0, 1.0, 1.0),
        ];
        // The fourth jet is just below the medium working point.
        let events = batch(&[(&jets, &[0.9, 0.8, 0.7, 0.186])]);
        let out = produce(&pairing(""), "res", &events).unwrap();
        assert_eq!(
            out.primitive::<hh4b_framework::arrow::datatypes::Int32Type>("res.n_tagged")
                .unwrap(),
            &[3]
        );
        assert_eq!(f32s(&out, "res.m1"), [None]);
        assert_eq!(f32s(&out, "res.b_sum"), [None]);
    }

    #[test]
    fn the_pairing_with_the_smallest_d_hh_wins_outside_the_tie_window() {
        // Two back-to-back dijets: (j0, j1) at φ ≈ 0 and (j2, j3) at φ ≈ π, each pair with a
        // small opening angle, so the "right" pairing has two light masses of similar size
        // and the other two pairings have one light and one very heavy candidate.
        let jets = [
            jet(120.0, 0.0, 0.0),
            jet(100.0, 0.0, 0.9),
            jet(110.0, 0.0, 3.1416),
            jet(90.0, 0.0, 3.1416 + 1.0),
        ];
        let events = batch(&[(&jets, &[0.9, 0.9, 0.9, 0.9])]);
        let p = pairing("tie_window = 0.0");
        let out = produce(&p, "res", &events).unwrap();
        let pj = |k: usize| {
            PseudoJet::new(
                jets[k][2] as f64,
                jets[k][3] as f64,
                jets[k][4] as f64,
                jets[k][5] as f64,
            )
        };
        let (a, b) = (pj(0).add(&pj(1)), pj(2).add(&pj(3)));
        let (h1, h2) = if a.pt() >= b.pt() { (a, b) } else { (b, a) };
        let m1 = f32s(&out, "res.m1")[0].unwrap() as f64;
        let m2 = f32s(&out, "res.m2")[0].unwrap() as f64;
        assert!(
            (m1 - h1.m()).abs() < 1e-3 && (m2 - h2.m()).abs() < 1e-3,
            "{m1} {m2}"
        );
        let d = (h1.m() - 1.04 * h2.m()).abs() / (1.0f64 + 1.04 * 1.04).sqrt();
        assert!((f32s(&out, "res.d_hh")[0].unwrap() as f64 - d).abs() < 1e-3);
        assert!((f32s(&out, "res.b_sum")[0].unwrap() - 3.6).abs() < 1e-6);
    }

    #[test]
    fn inside_the_tie_window_the_larger_rest_frame_pt_wins() {
        // Worked out by hand (m_H1, m_H2, d_HH, rest-frame pT):
        //   {01}{23}: 155.965, 197.294, 34.116, 85.198
        //   {02}{13}: 155.965,  72.973, 55.499, 153.425
        //   {03}{12}: 197.737, 180.278,  7.103, 56.969
        // The two smallest d_HH differ by 27.0 GeV: inside 30 GeV the larger pT ({01}{23})
        // wins; with a 20 GeV window the smallest d_HH does. {02}{13}, third in d_HH, never
        // wins despite its pT.
        let jets: [PseudoJet; 4] = [
            PseudoJet::new(120.0, 10.0, 30.0, 130.0),
            PseudoJet::new(-60.0, 50.0, -20.0, 85.0),
            PseudoJet::new(20.0, -90.0, 40.0, 105.0),
            PseudoJet::new(-70.0, 20.0, 10.0, 80.0),
        ];
        let close = |c: &Candidates, m1: f64, m2: f64, d: f64| {
            (c.h1.m() - m1).abs() < 1e-3
                && (c.h2.m() - m2).abs() < 1e-3
                && (c.d_hh - d).abs() < 1e-3
        };
        let tie = pair(&jets, 1.04, 30.0);
        assert!(close(&tie, 155.965, 197.294, 34.116), "{}", tie.d_hh);
        assert!((tie.leading_pt_in_rest_frame() - 85.198).abs() < 1e-3);
        let narrow = pair(&jets, 1.04, 20.0);
        assert!(close(&narrow, 197.737, 180.278, 7.103), "{}", narrow.d_hh);
    }

    #[test]
    fn the_rest_frame_pt_is_the_same_for_both_candidates() {
        let h1 = PseudoJet::new(150.0, 20.0, 300.0, 380.0);
        let h2 = PseudoJet::new(-40.0, 60.0, -50.0, 160.0);
        let hh = h1.add(&h2);
        assert!((boosted_pt(&h1, &hh) - boosted_pt(&h2, &hh)).abs() < 1e-9);
        // At rest the pT is unchanged.
        let rest = PseudoJet::new(0.0, 0.0, 0.0, 250.0);
        assert!((boosted_pt(&h1, &rest) - h1.pt()).abs() < 1e-12);
    }

    #[test]
    fn a_nan_score_names_the_event_and_jet() {
        let jets = [jet(100.0, 0.0, 0.0)];
        let events = batch(&[(&jets, &[f32::NAN])]);
        let e = produce(&pairing(""), "res", &events)
            .unwrap_err()
            .to_string();
        assert!(e.contains("'tag.B' is NaN for jet 0"), "{e}");
    }

    #[test]
    fn bad_parameters_are_refused() {
        let e = configure::<ResolvedPairing>("jets = 'ak4'\nscore = 'b'\nalpha = 0.0").unwrap_err();
        assert!(e[0].contains("alpha positive"), "{e:?}");
    }
}
