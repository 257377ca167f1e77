//! A pair of per-event momentum lists (p_x, p_y), read and checked in one place for the
//! modules that work on transverse momenta (`BoostProxy`, `ScalarPtSum`).

use hh4b_framework::arrow::datatypes::{DataType, Float32Type};
use hh4b_framework::{ColumnSpec, EventBatch, ModuleError, list_of};

/// The names of a p_x and a p_y list column (List<Float32>, GeV), one entry per object.
#[derive(Debug)]
pub(crate) struct TransverseMomenta {
    pub px: String,
    pub py: String,
    /// What the entries are, for messages ("particles", "b hadrons").
    pub objects: &'static str,
}

impl TransverseMomenta {
    /// The two columns, as a module declares them.
    pub fn consumes(&self) -> Vec<ColumnSpec> {
        [&self.px, &self.py]
            .map(|name| ColumnSpec::exact(name, list_of(DataType::Float32)))
            .into()
    }

    /// Each event's (p_x, p_y). An event whose lists differ in length or hold a value that is
    /// not finite is an error naming the event, the column and the entry.
    pub fn per_event<'a>(
        &self,
        events: &'a EventBatch,
    ) -> Result<Vec<(&'a [f32], &'a [f32])>, ModuleError> {
        let px = events.jagged::<Float32Type>(&self.px)?;
        let py = events.jagged::<Float32Type>(&self.py)?;
        (0..px.len())
            .map(|row| {
                let (x, y) = (px.event(row), py.event(row));
                if x.len() != y.len() {
                    let message = format!(
                        "{} has {} {}, {} has {}",
                        self.px,
                        x.len(),
                        self.objects,
                        self.py,
                        y.len()
                    );
                    return Err(ModuleError::event(row, message));
                }
                if let Some(i) = x.iter().chain(y).position(|v| !v.is_finite()) {
                    let (column, entry) = match i < x.len() {
                        true => (&self.px, i),
                        false => (&self.py, i - x.len()),
                    };
                    let message = format!("{column}[{entry}] is not a finite number");
                    return Err(ModuleError::event(row, message));
                }
                Ok((x, y))
            })
            .collect()
    }
}
