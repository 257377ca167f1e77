//! The trigger's jet selection: jets above a pT threshold inside |η| < η_max, by decreasing pT.

use hh4b_framework::arrow::datatypes::Float32Type;
use hh4b_framework::{ColumnSpec, EventBatch, Jagged, ModuleError, list_of};

/// The paper's trigger jets: pT > 30 GeV (Appendix "Physics samples and trigger selections").
pub(crate) fn default_jet_pt_min() -> f64 {
    30.0
}

/// The paper's trigger jets: |η| < 2.5 (same section).
pub(crate) fn default_jet_abs_eta_max() -> f64 {
    2.5
}

/// Which jets of a collection the trigger counts.
#[derive(Debug, Clone)]
pub struct JetSelection {
    /// Jet collection: the label of a clustering producer (reads `{jets}.pt`, `{jets}.eta`).
    pub jets: String,
    /// Jets count if pT > jet_pt_min (GeV).
    pub jet_pt_min: f64,
    /// Jets count if |η| < jet_abs_eta_max.
    pub jet_abs_eta_max: f64,
}

impl JetSelection {
    /// A selection; the thresholds must be numbers.
    pub(crate) fn new(
        jets: &str,
        jet_pt_min: f64,
        jet_abs_eta_max: f64,
    ) -> Result<Self, ModuleError> {
        if jet_pt_min.is_nan() || jet_abs_eta_max.is_nan() {
            return Err(ModuleError::config(
                "jet_pt_min and jet_abs_eta_max must be numbers",
            ));
        }
        Ok(JetSelection {
            jets: jets.to_string(),
            jet_pt_min,
            jet_abs_eta_max,
        })
    }

    /// The pT and η columns.
    pub(crate) fn columns(&self) -> [String; 2] {
        [format!("{}.pt", self.jets), format!("{}.eta", self.jets)]
    }

    /// The columns it reads, as declarations.
    pub(crate) fn consumes(&self) -> Vec<ColumnSpec> {
        self.columns()
            .into_iter()
            .map(|c| {
                ColumnSpec::exact(
                    c,
                    list_of(hh4b_framework::arrow::datatypes::DataType::Float32),
                )
            })
            .collect()
    }

    /// Reads the columns of a batch.
    pub(crate) fn read<'a>(&self, events: &'a EventBatch) -> Result<Columns<'a>, ModuleError> {
        let [pt, eta] = self.columns();
        Ok(Columns {
            pt: events.jagged::<Float32Type>(&pt)?,
            eta: events.jagged::<Float32Type>(&eta)?,
            names: [pt, eta],
        })
    }

    /// Indices of the selected jets of event `row`, by decreasing pT (stable), with their pT.
    pub(crate) fn select(
        &self,
        c: &Columns<'_>,
        row: usize,
    ) -> Result<Vec<(usize, f32)>, ModuleError> {
        let (pt, eta) = (c.pt.event(row), c.eta.event(row));
        if pt.len() != eta.len() {
            return Err(ModuleError::event(
                row,
                format!(
                    "'{}' has {} jets but '{}' has {}",
                    c.names[0],
                    pt.len(),
                    c.names[1],
                    eta.len()
                ),
            ));
        }
        let mut out = Vec::with_capacity(pt.len());
        for (i, (&p, &e)) in pt.iter().zip(eta).enumerate() {
            if p.is_nan() || e.is_nan() {
                return Err(ModuleError::event(
                    row,
                    format!("jet {i} has a NaN in '{}' or '{}'", c.names[0], c.names[1]),
                ));
            }
            if p as f64 > self.jet_pt_min && (e.abs() as f64) < self.jet_abs_eta_max {
                out.push((i, p));
            }
        }
        out.sort_by(|a, b| b.1.total_cmp(&a.1));
        Ok(out)
    }
}

/// The pT and η columns of a batch.
pub(crate) struct Columns<'a> {
    pt: Jagged<'a, f32>,
    eta: Jagged<'a, f32>,
    names: [String; 2],
}

impl Columns<'_> {
    /// The number of jets of event `row`.
    pub(crate) fn n_jets(&self, row: usize) -> usize {
        self.pt.count(row)
    }
}

/// Reads a per-jet `List<Float32>` column aligned with the jets; `row` and `n_jets` check it.
pub(crate) fn aligned<'a>(
    values: &Jagged<'a, f32>,
    name: &str,
    row: usize,
    n_jets: usize,
) -> Result<&'a [f32], ModuleError> {
    let v = values.event(row);
    if v.len() != n_jets {
        return Err(ModuleError::event(
            row,
            format!("'{name}' has {} entries for {n_jets} jets", v.len()),
        ));
    }
    Ok(v)
}
