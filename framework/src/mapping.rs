//! Schema mapping for every source: `rename` and `cast` in the `[source]` table.
//!
//! ```toml
//! [source]
//! type = "RootSource"
//! files = ["delphes.root"]
//! rename = { part_pt = "Particle_PT", part_eta = "Particle_Eta" }   # new name = "its column"
//! cast = { part_pt = "float32", nparticles = "int32" }               # after renaming
//! ```
//!
//! The framework takes these keys out before the source reads its own parameters, checks
//! them against the source's schema when the job is built (unknown columns with a suggestion,
//! names that collide, casts between types that cannot be cast) and applies them to every
//! batch on the worker that decodes it. A cast of a list column casts its items. Casts refuse
//! to change a value: an integer that does not fit, or a float with a fraction cast to an
//! integer, is an error naming the column and the row.

use crate::config::SourceKeys;
use crate::error::{ModuleError, did_you_mean};
use crate::module::{PendingBatch, Source};
use arrow::array::{Array, ArrayRef, RecordBatch, RecordBatchOptions};
use arrow::compute::{CastOptions, can_cast_types, cast_with_options};
use arrow::datatypes::{DataType, Field, Schema, SchemaRef};
use std::sync::Arc;

/// The type names `cast` accepts.
const TYPES: [(&str, DataType); 11] = [
    ("bool", DataType::Boolean),
    ("int8", DataType::Int8),
    ("int16", DataType::Int16),
    ("int32", DataType::Int32),
    ("int64", DataType::Int64),
    ("uint8", DataType::UInt8),
    ("uint16", DataType::UInt16),
    ("uint32", DataType::UInt32),
    ("uint64", DataType::UInt64),
    ("float32", DataType::Float32),
    ("float64", DataType::Float64),
];

/// One output column: which input column, and its type if cast.
struct Column {
    input: usize,
    cast: Option<DataType>,
}

/// A source whose columns are renamed and cast.
pub(crate) struct MappedSource {
    inner: Box<dyn Source>,
    schema: SchemaRef,
    columns: Arc<Vec<Column>>,
}

/// The element type of a column (the item type of a list).
fn element(dt: &DataType) -> &DataType {
    match dt {
        DataType::List(item) | DataType::LargeList(item) => item.data_type(),
        other => other,
    }
}

/// `dt` with its element type replaced by `to`.
fn with_element(dt: &DataType, to: &DataType) -> DataType {
    match dt {
        DataType::List(item) => {
            DataType::List(Arc::new(item.as_ref().clone().with_data_type(to.clone())))
        }
        DataType::LargeList(item) => {
            DataType::LargeList(Arc::new(item.as_ref().clone().with_data_type(to.clone())))
        }
        _ => to.clone(),
    }
}

impl MappedSource {
    /// Wraps `inner`, or returns every problem with the mapping.
    pub(crate) fn wrap(
        inner: Box<dyn Source>,
        keys: &SourceKeys,
    ) -> Result<Box<dyn Source>, Vec<String>> {
        if keys.is_empty() {
            return Ok(inner);
        }
        let input = inner.schema();
        let input_names: Vec<&str> = input.fields().iter().map(|f| f.name().as_str()).collect();
        let mut errors = Vec::new();
        let mut names: Vec<String> = input_names.iter().map(|n| n.to_string()).collect();
        let mut renamed = vec![false; names.len()];
        for (new, old) in &keys.rename {
            match input_names.iter().position(|n| n == old) {
                None => errors.push(format!(
                    "rename: the source has no column '{old}'{}",
                    did_you_mean(old, input_names.iter().copied())
                )),
                Some(i) if renamed[i] => errors.push(format!("rename: '{old}' is renamed twice")),
                Some(i) => {
                    names[i] = new.clone();
                    renamed[i] = true;
                }
            }
        }
        for (i, name) in names.iter().enumerate() {
            if names[..i].contains(name) {
                errors.push(format!(
                    "rename: two columns would be called '{name}' (rename the source's '{name}' too, or pick another name)"
                ));
            }
        }
        let mut columns: Vec<Column> = (0..names.len())
            .map(|input| Column { input, cast: None })
            .collect();
        for (name, to) in &keys.cast {
            let Some(i) = names.iter().position(|n| n == name) else {
                let hint = match keys.rename.iter().find(|(_, old)| old == name) {
                    Some((new, _)) => format!(" ('{name}' is renamed: cast '{new}')"),
                    None => did_you_mean(name, names.iter().map(String::as_str)),
                };
                errors.push(format!("cast: no column '{name}'{hint}"));
                continue;
            };
            match cast_target(input.field(i).data_type(), to) {
                Ok(dt) => columns[i].cast = Some(dt),
                Err(m) => errors.push(format!("cast: column '{name}': {m}")),
            }
        }
        if !errors.is_empty() {
            return Err(errors);
        }
        let fields: Vec<Field> = columns
            .iter()
            .zip(&names)
            .map(|(c, name)| {
                let f = input.field(c.input);
                let dt = c.cast.clone().unwrap_or_else(|| f.data_type().clone());
                Field::new(name, dt, f.is_nullable())
            })
            .collect();
        Ok(Box::new(MappedSource {
            inner,
            schema: Arc::new(Schema::new(fields)),
            columns: Arc::new(columns),
        }))
    }
}

/// The type a column of type `from` gets when cast to the type named `to`.
fn cast_target(from: &DataType, to: &str) -> Result<DataType, String> {
    let target = TYPES
        .iter()
        .find(|(n, _)| *n == to)
        .map(|(_, dt)| dt.clone())
        .ok_or_else(|| {
            let names: Vec<&str> = TYPES.iter().map(|(n, _)| *n).collect();
            format!(
                "unknown type '{to}'{} (types: {})",
                did_you_mean(to, names.iter().copied()),
                names.join(", ")
            )
        })?;
    let item = element(from);
    if !(item.is_numeric() || *item == DataType::Boolean) || !can_cast_types(item, &target) {
        return Err(format!(
            "cannot cast {} to {to}: only numbers and bools, or lists of them, can be cast",
            crate::column::type_name(from)
        ));
    }
    Ok(with_element(from, &target))
}

/// Casts one column, refusing to change a value.
fn cast_column(array: &ArrayRef, to: &DataType, name: &str) -> Result<ArrayRef, ModuleError> {
    let options = CastOptions {
        safe: false,
        ..Default::default()
    };
    let fail = |m: String| ModuleError::batch(format!("cast of column '{name}': {m}"));
    let out = cast_with_options(array, to, &options).map_err(|e| fail(e.to_string()))?;
    let (from_item, to_item) = (element(array.data_type()), element(to));
    if from_item.is_floating() && to_item.is_integer() {
        let back = cast_with_options(&out, array.data_type(), &options)
            .map_err(|e| fail(e.to_string()))?;
        if back.to_data() != array.to_data() {
            return Err(fail(format!(
                "a value has a fraction (or is NaN) and would change as {}",
                crate::column::type_name(to)
            )));
        }
    }
    Ok(out)
}

impl MappedSource {
    fn apply(
        batch: RecordBatch,
        schema: SchemaRef,
        columns: &[Column],
    ) -> Result<RecordBatch, ModuleError> {
        let mut arrays = Vec::with_capacity(columns.len());
        for (c, field) in columns.iter().zip(schema.fields()) {
            let array = batch.column(c.input);
            arrays.push(match &c.cast {
                None => array.clone(),
                Some(dt) => cast_column(array, dt, field.name())?,
            });
        }
        let options = RecordBatchOptions::new().with_row_count(Some(batch.num_rows()));
        RecordBatch::try_new_with_options(schema, arrays, &options).map_err(ModuleError::batch)
    }
}

impl Source for MappedSource {
    fn schema(&self) -> SchemaRef {
        self.schema.clone()
    }

    fn total_events(&self) -> Option<u64> {
        self.inner.total_events()
    }

    fn origin(&self) -> String {
        self.inner.origin()
    }

    fn parts(&self) -> Option<Vec<u64>> {
        self.inner.parts()
    }

    fn keep_parts(&mut self, parts: std::ops::Range<usize>) -> Result<(), ModuleError> {
        self.inner.keep_parts(parts)
    }

    fn skipped_files(&self) -> Vec<crate::report::SkippedFile> {
        self.inner.skipped_files()
    }

    fn next_batch(&mut self, max_rows: usize) -> Result<Option<PendingBatch>, ModuleError> {
        let Some(pending) = self.inner.next_batch(max_rows)? else {
            return Ok(None);
        };
        let (schema, columns) = (self.schema.clone(), self.columns.clone());
        Ok(Some(pending.map(move |batch| {
            MappedSource::apply(batch, schema, &columns)
        })))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::jagged::JaggedBuilder;
    use arrow::array::{Float64Array, Int64Array};
    use arrow::datatypes::Float64Type;

    /// A source of one batch.
    struct OneBatch(Option<RecordBatch>);

    impl Source for OneBatch {
        fn schema(&self) -> SchemaRef {
            self.0
                .as_ref()
                .map(|b| b.schema())
                .unwrap_or_else(|| Arc::new(Schema::empty()))
        }
        fn total_events(&self) -> Option<u64> {
            None
        }
        fn next_batch(&mut self, _: usize) -> Result<Option<PendingBatch>, ModuleError> {
            Ok(self.0.take().map(PendingBatch::ready))
        }
    }

    fn source(pt: Vec<f64>) -> Box<dyn Source> {
        let mut list = JaggedBuilder::<Float64Type>::default();
        list.push_event(&pt);
        let batch = RecordBatch::try_from_iter([
            ("Particle_PT", list.finish()),
            ("N", Arc::new(Int64Array::from(vec![7])) as ArrayRef),
            ("x", Arc::new(Float64Array::from(vec![1.0])) as ArrayRef),
        ])
        .unwrap();
        Box::new(OneBatch(Some(batch)))
    }

    fn keys(rename: &[(&str, &str)], cast: &[(&str, &str)]) -> SourceKeys {
        let own = |v: &[(&str, &str)]| {
            v.iter()
                .map(|(a, b)| (a.to_string(), b.to_string()))
                .collect()
        };
        SourceKeys {
            rename: own(rename),
            cast: own(cast),
        }
    }

    fn errors(k: SourceKeys) -> Vec<String> {
        match MappedSource::wrap(source(vec![1.0]), &k) {
            Ok(_) => Vec::new(),
            Err(e) => e,
        }
    }

    #[test]
    fn renames_and_casts_items_of_lists() {
        let k = keys(
            &[("part_pt", "Particle_PT"), ("n", "N")],
            &[("part_pt", "float32"), ("n", "int32")],
        );
        let mut s = MappedSource::wrap(source(vec![1.5, 2.0]), &k).unwrap();
        let names: Vec<String> = s
            .schema()
            .fields()
            .iter()
            .map(|f| f.name().clone())
            .collect();
        assert_eq!(names, ["part_pt", "n", "x"]);
        let batch = s.next_batch(10).unwrap().unwrap().materialize().unwrap();
        assert_eq!(batch.schema(), s.schema());
        assert_eq!(
            batch.column(0).data_type(),
            &crate::column::list_of(DataType::Float32)
        );
        assert_eq!(batch.column(1).data_type(), &DataType::Int32);
    }

    #[test]
    fn mistakes_are_found_before_the_first_event() {
        let e = errors(keys(&[("pt", "Particle_Pt")], &[]));
        assert_eq!(
            e,
            ["rename: the source has no column 'Particle_Pt' (did you mean 'Particle_PT'?)"]
        );
        let e = errors(keys(&[("x", "N")], &[]));
        assert!(e[0].contains("two columns would be called 'x'"), "{e:?}");
        let e = errors(keys(
            &[("n", "N")],
            &[("N", "int32"), ("x", "float33"), ("n", "utf8")],
        ));
        assert_eq!(e[0], "cast: no column 'N' ('N' is renamed: cast 'n')");
        assert!(
            e[1].starts_with("cast: column 'x': unknown type 'float33' (did you mean 'float32'?)"),
            "{e:?}"
        );
        assert!(e[2].contains("unknown type 'utf8'"), "{e:?}");
    }

    /// The first batch of the test source with `pt` cast to `to`.
    fn cast_pt(pt: f64, to: &str) -> Result<RecordBatch, String> {
        let mut s =
            MappedSource::wrap(source(vec![pt]), &keys(&[], &[("Particle_PT", to)])).unwrap();
        let pending = s.next_batch(10).unwrap().unwrap();
        pending.materialize().map_err(|e| e.to_string())
    }

    #[test]
    fn a_cast_that_would_change_a_value_is_an_error() {
        let e = cast_pt(1.5, "int32").unwrap_err();
        assert!(
            e.contains("cast of column 'Particle_PT': a value has a fraction"),
            "{e}"
        );
        let e = cast_pt(300.0, "int8").unwrap_err();
        assert!(e.contains("cast of column 'Particle_PT'"), "{e}");
        assert!(cast_pt(3.0, "int8").is_ok());
    }
}
