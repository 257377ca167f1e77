//! `FourJet`: the resolved trigger's kinematic part ("4j"): four leading selected jets above
//! per-position pT thresholds and the scalar sum HT of the selected jets above a threshold.

use super::selection::{JetSelection, default_jet_abs_eta_max, default_jet_pt_min};
use hh4b_framework::arrow::array::BooleanArray;
use hh4b_framework::{BuildContext, ColumnSpec, Configurable, EventBatch, Filter, ModuleError};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// The paper's leading-jet thresholds (Appendix "Physics samples and trigger selections").
fn default_leading_pt_min() -> Vec<f64> {
    vec![75.0, 60.0, 45.0, 40.0]
}

/// The paper's HT threshold (same section).
fn default_ht_min() -> f64 {
    330.0
}

/// Parameters of [`FourJet`]; the paper's values in `configs/trigger.toml`.
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct FourJetParams {
    /// Jet collection: the label of a clustering producer; reads `{jets}.pt` and `{jets}.eta`.
    pub jets: String,
    /// Jets count if pT > jet_pt_min (GeV). The paper: 30.
    #[serde(default = "default_jet_pt_min")]
    pub jet_pt_min: f64,
    /// Jets count if |η| < jet_abs_eta_max. The paper: 2.5.
    #[serde(default = "default_jet_abs_eta_max")]
    pub jet_abs_eta_max: f64,
    /// The k-th leading selected jet needs pT > leading_pt_min[k] (GeV); as many jets as entries
    /// are required. The paper: [75, 60, 45, 40].
    #[serde(default = "default_leading_pt_min")]
    pub leading_pt_min: Vec<f64>,
    /// The scalar pT sum of all selected jets must exceed ht_min (GeV). The paper: 330.
    #[serde(default = "default_ht_min")]
    pub ht_min: f64,
}

/// Passes events whose leading selected jets pass `leading_pt_min` and whose HT > `ht_min`.
#[derive(Debug)]
pub struct FourJet {
    p: FourJetParams,
    selection: JetSelection,
}

impl Configurable for FourJet {
    const TYPE: &'static str = "FourJet";
    const SUMMARY: &'static str =
        "Resolved trigger '4j': leading selected jets above pT thresholds and HT above a threshold";
    type Params = FourJetParams;

    fn build(p: FourJetParams, _ctx: &BuildContext) -> Result<Self, ModuleError> {
        let selection = JetSelection::new(&p.jets, p.jet_pt_min, p.jet_abs_eta_max)?;
        if p.leading_pt_min.is_empty() || p.leading_pt_min.iter().any(|x| x.is_nan()) {
            return Err(ModuleError::config(
                "leading_pt_min must list at least one number",
            ));
        }
        if p.ht_min.is_nan() {
            return Err(ModuleError::config("ht_min must be a number"));
        }
        Ok(FourJet { p, selection })
    }
}

impl Filter for FourJet {
    fn consumes(&self) -> Vec<ColumnSpec> {
        self.selection.consumes()
    }

    fn filter(&self, events: &EventBatch) -> Result<BooleanArray, ModuleError> {
        let cols = self.selection.read(events)?;
        let mut out = Vec::with_capacity(events.num_rows());
        for row in 0..events.num_rows() {
            let jets = self.selection.select(&cols, row)?;
            let ht: f64 = jets.iter().map(|&(_, pt)| pt as f64).sum();
            let leading = jets.len() >= self.p.leading_pt_min.len()
                && jets
                    .iter()
                    .zip(&self.p.leading_pt_min)
                    .all(|(&(_, pt), &min)| pt as f64 > min);
            out.push(leading && ht > self.p.ht_min);
        }
        Ok(BooleanArray::from(out))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hh4b_framework::harness::{BatchBuilder, configure, filter};

    /// The defaults are the paper's numbers.
    const PAPER: &str = "jets = 'ak4'";

    fn run(pt: &[&[f32]], eta: &[&[f32]]) -> Vec<bool> {
        let f: FourJet = configure(PAPER).unwrap();
        let events = BatchBuilder::new(pt.len())
            .list_f32("ak4.pt", pt)
            .list_f32("ak4.eta", eta)
            .build();
        filter(&f, &events).unwrap()
    }

    #[test]
    fn thresholds_are_strict() {
        let z = [0.0f32; 5];
        let pass = run(&[&[120.0, 80.0, 60.0, 50.0, 31.0]], &[&z]);
        assert_eq!(pass, [true]);
        // The fourth jet exactly at 40 GeV fails; so does HT exactly at 330 GeV.
        assert_eq!(run(&[&[130.0, 80.0, 60.0, 40.0, 31.0]], &[&z]), [false]);
        assert_eq!(run(&[&[145.0, 80.0, 60.0, 45.0]], &[&z[..4]]), [false]);
        // A 30 GeV jet is not selected (pT > 30), so it adds nothing to HT.
        assert_eq!(run(&[&[145.0, 80.0, 60.0, 45.0, 30.0]], &[&z]), [false]);
        assert_eq!(run(&[&[145.0, 80.0, 60.0, 45.0, 30.5]], &[&z]), [true]);
    }

    #[test]
    fn fewer_than_four_jets_fail() {
        assert_eq!(
            run(&[&[300.0, 200.0, 100.0], &[]], &[&[0.0; 3], &[]]),
            [false, false]
        );
    }

    #[test]
    fn jets_outside_the_tracker_do_not_count() {
        let pt: &[f32] = &[150.0, 100.0, 80.0, 60.0, 50.0];
        // The 100 GeV jet at |η| = 2.5 is dropped: the leading four become 150, 80, 60, 50.
        assert_eq!(run(&[pt], &[&[0.0, 2.5, 0.0, 0.0, 0.0]]), [true]);
        assert_eq!(run(&[pt], &[&[0.0, -2.5, 0.0, 0.0, 3.0]]), [false]);
        // Unsorted input is sorted by pT first.
        assert_eq!(run(&[&[50.0, 60.0, 80.0, 150.0]], &[&[0.0; 4]]), [true]);
    }

    #[test]
    fn nan_and_mismatched_columns_are_errors() {
        let f: FourJet = configure(PAPER).unwrap();
        let events = BatchBuilder::new(1)
            .list_f32("ak4.pt", &[&[f32::NAN]])
            .list_f32("ak4.eta", &[&[0.0]])
            .build();
        let err = filter(&f, &events).unwrap_err();
        assert_eq!(err.row(), Some(0));
        assert!(err.to_string().contains("ak4.pt"), "{err}");
        let events = BatchBuilder::new(1)
            .list_f32("ak4.pt", &[&[1.0, 2.0]])
            .list_f32("ak4.eta", &[&[0.0]])
            .build();
        assert!(
            filter(&f, &events)
                .unwrap_err()
                .to_string()
                .contains("has 2 jets")
        );
        assert!(configure::<FourJet>("jets = 'ak4'\nleading_pt_min = []\nht_min = 1.0").is_err());
    }
}
