//! The columns a job knows before the first event (the source's, then every product) and the
//! checks of what each module reads or writes against them.

use super::Place;
use crate::column::{ColumnSpec, type_name};
use crate::error::{ConfigError, did_you_mean};
use crate::module::Source;
use arrow::datatypes::{DataType, Field, FieldRef};
use std::collections::HashMap;
use std::sync::Arc;

/// The known columns, which producer makes each, and what cannot be checked.
pub(super) struct Columns {
    /// The source's columns, then every product, in order.
    pub fields: Vec<FieldRef>,
    /// The node producing each product.
    pub producer_of: HashMap<String, usize>,
    source_columns: Vec<String>,
    origin: String,
    /// Labels of the modules that failed to build: their products are unknown, so a column of
    /// one (`label.x`) is not checked rather than reported as missing (the module has reported
    /// its own problem).
    unbuilt: Vec<String>,
}

impl Columns {
    /// The source's columns (none if it failed to build).
    pub fn new(source: Option<&dyn Source>, unbuilt: Vec<String>) -> Columns {
        let fields: Vec<FieldRef> = source
            .map(|s| s.schema().fields().iter().cloned().collect())
            .unwrap_or_default();
        Columns {
            source_columns: fields.iter().map(|f| f.name().clone()).collect(),
            origin: source.map(|s| s.origin()).unwrap_or_default(),
            fields,
            producer_of: HashMap::new(),
            unbuilt,
        }
    }

    /// Adds the products of node `node`.
    pub fn add_products(&mut self, node: usize, products: &[(String, DataType)]) {
        for (name, dt) in products {
            self.producer_of.insert(name.clone(), node);
            self.fields
                .push(Arc::new(Field::new(name, dt.clone(), true)));
        }
    }

    /// The known columns with the trigger results (`path.<name>`, Boolean) that end-path
    /// modules see.
    pub fn with_trigger_results<'a>(&self, paths: impl Iterator<Item = &'a str>) -> Vec<FieldRef> {
        let mut fields = self.fields.clone();
        fields.extend(
            paths.map(|p| Arc::new(Field::new(format!("path.{p}"), DataType::Boolean, true))),
        );
        fields
    }

    /// Whether `name` is a product of a module that failed to build.
    pub fn of_unbuilt(&self, name: &str) -> bool {
        name.split_once('.')
            .is_some_and(|(label, _)| self.unbuilt.iter().any(|u| u == label))
    }

    /// " in <origin>" for a column of the source, so a type mismatch names the file.
    fn where_from(&self, column: &str) -> String {
        match self.source_columns.iter().any(|c| c == column) {
            true => format!(" in {}", self.origin),
            false => String::new(),
        }
    }

    /// Checks that every consumed column exists in `fields` with the right type; returns the
    /// producer nodes it depends on.
    pub fn check_consumes(
        &self,
        place: &Place,
        consumes: &[ColumnSpec],
        fields: &[FieldRef],
        errors: &mut Vec<ConfigError>,
    ) -> Vec<usize> {
        let mut deps = Vec::new();
        for c in consumes.iter().filter(|c| !self.of_unbuilt(&c.name)) {
            match fields.iter().find(|f| f.name() == &c.name) {
                None => {
                    let hint = if c.name.starts_with("path.") {
                        " (trigger results exist only for end-path modules)".to_string()
                    } else {
                        did_you_mean(&c.name, fields.iter().map(|f| f.name().as_str()))
                    };
                    errors.push(place.error(format!(
                        "consumes column '{}', which neither the source nor any producer provides{hint}",
                        c.name
                    )));
                }
                Some(f) if !c.ty.accepts(f.data_type()) => errors.push(place.error(format!(
                    "consumes column '{}' as {}, but it is {}{}",
                    c.name,
                    c.ty,
                    type_name(f.data_type()),
                    self.where_from(&c.name)
                ))),
                Some(_) => deps.extend(self.producer_of.get(&c.name).copied()),
            }
        }
        dedup(deps)
    }

    /// The fields an output writes: all of `fields`, or those matching its names and globs in
    /// order (patterns naming a product of an unbuilt module are left out).
    pub fn resolve_output(
        &self,
        place: &Place,
        patterns: Option<&[String]>,
        fields: &[FieldRef],
        errors: &mut Vec<ConfigError>,
    ) -> Vec<FieldRef> {
        let Some(patterns) = patterns else {
            return fields.to_vec();
        };
        let mut out: Vec<FieldRef> = Vec::new();
        for p in patterns.iter().filter(|p| !self.of_unbuilt(p)) {
            let pattern = match glob::Pattern::new(p) {
                Ok(pattern) => pattern,
                Err(e) => {
                    errors.push(place.error(format!("columns: bad pattern '{p}': {e}")));
                    continue;
                }
            };
            let matched: Vec<&FieldRef> = fields
                .iter()
                .filter(|f| pattern.matches(f.name()))
                .collect();
            if matched.is_empty() {
                errors.push(place.error(format!(
                    "columns: '{p}' matches no column{}",
                    did_you_mean(p, fields.iter().map(|f| f.name().as_str()))
                )));
            }
            for f in matched {
                if !out.iter().any(|o| o.name() == f.name()) {
                    out.push(f.clone());
                }
            }
        }
        out
    }

    /// The producer nodes making any of `columns`.
    pub fn producers(&self, columns: &[String]) -> Vec<usize> {
        dedup(
            columns
                .iter()
                .filter_map(|n| self.producer_of.get(n).copied())
                .collect(),
        )
    }
}

fn dedup(mut v: Vec<usize>) -> Vec<usize> {
    v.sort_unstable();
    v.dedup();
    v
}
