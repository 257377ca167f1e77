//! `BoostedTrigger`: the boosted trigger: HT of the large-R jets above a pT threshold, and the
//! leading large-R jet's trimmed mass.

use hh4b_framework::arrow::array::BooleanArray;
use hh4b_framework::arrow::datatypes::{DataType, Float32Type};
use hh4b_framework::{
    BuildContext, ColumnSpec, Configurable, EventBatch, Filter, ModuleError, list_of,
};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// The paper's boosted trigger (Appendix "Physics samples and trigger selections"): AK8 jets
/// above 200 GeV enter HT ...
fn default_jet_pt_min() -> f64 {
    200.0
}

/// ... which must exceed 800 GeV ...
fn default_ht_min() -> f64 {
    800.0
}

/// ... and the leading AK8 jet's trimmed mass must exceed 50 GeV.
fn default_leading_trimmed_mass_min() -> f64 {
    50.0
}

/// Parameters of [`BoostedTrigger`]; the paper's values in `configs/trigger.toml`.
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct BoostedTriggerParams {
    /// Large-R jet collection (a clustering producer's label with trimming on): reads
    /// `{jets}.pt` and `{jets}.trimmed_mass`.
    pub jets: String,
    /// Jets with pT > jet_pt_min (GeV) enter HT. The paper: 200.
    #[serde(default = "default_jet_pt_min")]
    pub jet_pt_min: f64,
    /// HT of those jets must exceed ht_min (GeV). The paper: 800.
    #[serde(default = "default_ht_min")]
    pub ht_min: f64,
    /// The leading (highest-pT) jet's trimmed mass must exceed this (GeV). The paper: 50.
    #[serde(default = "default_leading_trimmed_mass_min")]
    pub leading_trimmed_mass_min: f64,
}

/// Passes events with HT(jets with pT > jet_pt_min) > ht_min and a leading jet with trimmed
/// mass > leading_trimmed_mass_min; events without jets fail.
#[derive(Debug)]
pub struct BoostedTrigger {
    p: BoostedTriggerParams,
    pt: String,
    trimmed_mass: String,
}

impl Configurable for BoostedTrigger {
    const TYPE: &'static str = "BoostedTrigger";
    const SUMMARY: &'static str = "Boosted trigger: HT of large-R jets above a pT threshold, and the leading jet's trimmed mass";
    type Params = BoostedTriggerParams;

    fn build(p: BoostedTriggerParams, _ctx: &BuildContext) -> Result<Self, ModuleError> {
        if [p.jet_pt_min, p.ht_min, p.leading_trimmed_mass_min]
            .iter()
            .any(|x| x.is_nan())
        {
            return Err(ModuleError::config("thresholds must be numbers"));
        }
        Ok(BoostedTrigger {
            pt: format!("{}.pt", p.jets),
            trimmed_mass: format!("{}.trimmed_mass", p.jets),
            p,
        })
    }
}

impl Filter for BoostedTrigger {
    fn consumes(&self) -> Vec<ColumnSpec> {
        [&self.pt, &self.trimmed_mass]
            .into_iter()
            .map(|c| ColumnSpec::exact(c, list_of(DataType::Float32)))
            .collect()
    }

    fn filter(&self, events: &EventBatch) -> Result<BooleanArray, ModuleError> {
        let pt = events.jagged::<Float32Type>(&self.pt)?;
        let tm = events.jagged::<Float32Type>(&self.trimmed_mass)?;
        let mut out = Vec::with_capacity(events.num_rows());
        for row in 0..events.num_rows() {
            let (pt, tm) = (pt.event(row), tm.event(row));
            if pt.len() != tm.len() {
                return Err(ModuleError::event(
                    row,
                    format!(
                        "'{}' has {} jets but '{}' has {}",
                        self.pt,
                        pt.len(),
                        self.trimmed_mass,
                        tm.len()
                    ),
                ));
            }
            if let Some(i) = pt.iter().chain(tm).position(|x| x.is_nan()) {
                let col = if i < pt.len() {
                    &self.pt
                } else {
                    &self.trimmed_mass
                };
                return Err(ModuleError::event(row, format!("'{col}' holds a NaN")));
            }
            let ht: f64 = pt
                .iter()
                .map(|&x| x as f64)
                .filter(|&x| x > self.p.jet_pt_min)
                .sum();
            // The leading jet by pT, whatever the input order (first of equal ones).
            let leading = (0..pt.len()).reduce(|a, b| if pt[b] > pt[a] { b } else { a });
            let mass_ok = leading.is_some_and(|i| tm[i] as f64 > self.p.leading_trimmed_mass_min);
            out.push(ht > self.p.ht_min && mass_ok);
        }
        Ok(BooleanArray::from(out))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hh4b_framework::harness::{BatchBuilder, configure, filter};

    fn run(pt: &[&[f32]], tm: &[&[f32]]) -> Vec<bool> {
        // The defaults are the paper's numbers.
        let f: BoostedTrigger = configure("jets = 'ak8'").unwrap();
        let events = BatchBuilder::new(pt.len())
            .list_f32("ak8.pt", pt)
            .list_f32("ak8.trimmed_mass", tm)
            .build();
        filter(&f, &events).unwrap()
    }

    #[test]
    fn thresholds_are_strict() {
        assert_eq!(run(&[&[500.0, 301.0]], &[&[60.0, 10.0]]), [true]);
        assert_eq!(
            run(&[&[500.0, 300.0]], &[&[60.0, 10.0]]),
            [false],
            "HT exactly 800"
        );
        assert_eq!(
            run(&[&[500.0, 301.0]], &[&[50.0, 90.0]]),
            [false],
            "m_trim exactly 50"
        );
        // A 200 GeV jet is not above 200 and adds nothing to HT.
        assert_eq!(run(&[&[601.0, 200.0]], &[&[60.0, 0.0]]), [false]);
        assert_eq!(run(&[&[601.0, 200.5]], &[&[60.0, 0.0]]), [true]);
    }

    #[test]
    fn the_leading_jet_is_the_highest_pt_one_and_no_jets_fail() {
        assert_eq!(run(&[&[301.0, 500.0]], &[&[90.0, 40.0]]), [false]);
        assert_eq!(run(&[&[301.0, 500.0]], &[&[40.0, 90.0]]), [true]);
        assert_eq!(run(&[&[]], &[&[]]), [false]);
    }

    #[test]
    fn mismatched_columns_are_errors() {
        let f: BoostedTrigger = configure(
            "jets = 'ak8'\njet_pt_min = 200.0\nht_min = 800.0\nleading_trimmed_mass_min = 50.0",
        )
        .unwrap();
        let events = BatchBuilder::new(1)
            .list_f32("ak8.pt", &[&[500.0]])
            .list_f32("ak8.trimmed_mass", &[&[]])
            .build();
        assert!(
            filter(&f, &events)
                .unwrap_err()
                .to_string()
                .contains("has 1 jets")
        );
    }
}
