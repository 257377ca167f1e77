//! `BTagCount`: the b-tag part of the resolved triggers: at least k of the leading selected
//! jets with a per-jet B score above a working-point threshold ("3b", "2b").

use super::selection::{JetSelection, aligned, default_jet_abs_eta_max, default_jet_pt_min};
use hh4b_framework::arrow::array::BooleanArray;
use hh4b_framework::arrow::datatypes::{DataType, Float32Type};
use hh4b_framework::{
    BuildContext, ColumnSpec, Configurable, EventBatch, Filter, ModuleError, list_of,
};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// The paper's triggers look at the four leading selected jets (MODELS.md, trigger logic).
fn default_n_leading() -> usize {
    4
}

/// Parameters of [`BTagCount`]; the paper's values in `configs/trigger.toml`.
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct BTagCountParams {
    /// Jet collection: the label of a clustering producer; reads `{jets}.pt` and `{jets}.eta`.
    pub jets: String,
    /// Jets count if pT > jet_pt_min (GeV). The paper: 30.
    #[serde(default = "default_jet_pt_min")]
    pub jet_pt_min: f64,
    /// Jets count if |η| < jet_abs_eta_max. The paper: 2.5.
    #[serde(default = "default_jet_abs_eta_max")]
    pub jet_abs_eta_max: f64,
    /// Per-jet B score (List<Float32>), one entry per jet of the collection in its order
    /// (untagged jets carry a value at or below every threshold, e.g. −1).
    pub score: String,
    /// How many leading selected jets are looked at.
    #[serde(default = "default_n_leading")]
    pub n_leading: usize,
    /// At least this many of them need score > score_min (3 for "3b", 2 for "2b").
    pub min_count: usize,
    /// The working point: loose 0.0243 ("3b"), tight 0.643 ("2b").
    pub score_min: f64,
}

/// Passes events with at least `min_count` of the `n_leading` leading selected jets above
/// `score_min`; fewer selected jets simply offer fewer candidates.
#[derive(Debug)]
pub struct BTagCount {
    p: BTagCountParams,
    selection: JetSelection,
}

impl Configurable for BTagCount {
    const TYPE: &'static str = "BTagCount";
    const SUMMARY: &'static str = "Resolved trigger b-tag count: >= k of the leading selected jets with B score above a threshold";
    type Params = BTagCountParams;

    fn build(p: BTagCountParams, _ctx: &BuildContext) -> Result<Self, ModuleError> {
        let selection = JetSelection::new(&p.jets, p.jet_pt_min, p.jet_abs_eta_max)?;
        if p.min_count == 0 || p.min_count > p.n_leading {
            return Err(ModuleError::config(format!(
                "min_count = {} must be in 1..=n_leading ({})",
                p.min_count, p.n_leading
            )));
        }
        if p.score_min.is_nan() {
            return Err(ModuleError::config("score_min must be a number"));
        }
        Ok(BTagCount { p, selection })
    }
}

impl Filter for BTagCount {
    fn consumes(&self) -> Vec<ColumnSpec> {
        let mut c = self.selection.consumes();
        c.push(ColumnSpec::exact(&self.p.score, list_of(DataType::Float32)));
        c
    }

    fn filter(&self, events: &EventBatch) -> Result<BooleanArray, ModuleError> {
        let cols = self.selection.read(events)?;
        let scores = events.jagged::<Float32Type>(&self.p.score)?;
        let mut out = Vec::with_capacity(events.num_rows());
        for row in 0..events.num_rows() {
            let jets = self.selection.select(&cols, row)?;
            let s = aligned(&scores, &self.p.score, row, cols.n_jets(row))?;
            let mut tagged = 0;
            for &(i, _) in jets.iter().take(self.p.n_leading) {
                if s[i].is_nan() {
                    return Err(ModuleError::event(
                        row,
                        format!("'{}' is NaN for jet {i}", self.p.score),
                    ));
                }
                if s[i] as f64 > self.p.score_min {
                    tagged += 1;
                }
            }
            out.push(tagged >= self.p.min_count);
        }
        Ok(BooleanArray::from(out))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hh4b_framework::harness::{BatchBuilder, configure, filter};

    fn run(k: usize, wp: f64, pt: &[&[f32]], eta: &[&[f32]], b: &[&[f32]]) -> Vec<bool> {
        let f: BTagCount = configure(&format!(
            "jets = 'ak4'\nscore = 'tag.B'\nmin_count = {k}\nscore_min = {wp}"
        ))
        .unwrap();
        let events = BatchBuilder::new(pt.len())
            .list_f32("ak4.pt", pt)
            .list_f32("ak4.eta", eta)
            .list_f32("tag.B", b)
            .build();
        filter(&f, &events).unwrap()
    }

    const PT: &[f32] = &[100.0, 80.0, 60.0, 50.0, 40.0];
    const ETA: &[f32] = &[0.0; 5];

    #[test]
    fn three_loose_tags_among_the_leading_four() {
        assert_eq!(
            run(3, 0.0243, &[PT], &[ETA], &[&[0.5, 0.03, 0.9, 0.0, 0.9]]),
            [true]
        );
        // A score exactly at the threshold is not a tag; the fifth jet does not count.
        let at = 0.0243f32 as f64;
        assert_eq!(
            run(3, at, &[PT], &[ETA], &[&[0.5, 0.0243, 0.9, 0.0, 0.9]]),
            [false]
        );
    }

    #[test]
    fn fewer_than_four_jets_offer_fewer_candidates() {
        assert_eq!(
            run(2, 0.643, &[&[100.0, 80.0]], &[&[0.0, 0.0]], &[&[0.7, 0.8]]),
            [true]
        );
        assert_eq!(run(2, 0.643, &[&[100.0]], &[&[0.0]], &[&[0.9]]), [false]);
        assert_eq!(run(2, 0.643, &[&[]], &[&[]], &[&[]]), [false]);
    }

    #[test]
    fn jets_outside_the_tracker_are_skipped_so_the_fifth_moves_up() {
        // The tagged leading jet at |η| = 2.6 does not count; the tagged fifth jet becomes fourth.
        let eta: &[f32] = &[2.6, 0.0, 0.0, 0.0, 0.0];
        let b: &[f32] = &[0.9, 0.9, 0.0, 0.0, 0.9];
        assert_eq!(run(2, 0.643, &[PT], &[eta], &[b]), [true]);
        assert_eq!(run(3, 0.643, &[PT], &[eta], &[b]), [false]);
    }

    #[test]
    fn misaligned_scores_and_bad_counts_are_errors() {
        let f: BTagCount =
            configure("jets = 'ak4'\nscore = 'tag.B'\nmin_count = 2\nscore_min = 0.5").unwrap();
        let events = BatchBuilder::new(1)
            .list_f32("ak4.pt", &[&[100.0, 50.0]])
            .list_f32("ak4.eta", &[&[0.0, 0.0]])
            .list_f32("tag.B", &[&[0.9]])
            .build();
        let err = filter(&f, &events).unwrap_err();
        assert!(
            err.to_string().contains("'tag.B' has 1 entries for 2 jets"),
            "{err}"
        );
        assert!(
            configure::<BTagCount>("jets = 'a'\nscore = 's'\nmin_count = 5\nscore_min = 0.1")
                .is_err()
        );
    }
}
