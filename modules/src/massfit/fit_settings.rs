//! The two-stage fit's settings ([`hh4b_massfit::FitConfig`]) as module parameters.
//!
//! The fields are passed through unchanged (flattened into the module's parameters), so the
//! library's struct stays the one definition; the schema `hh4b describe` shows is derived from
//! its serialised defaults rather than restated here.

use hh4b_massfit::FitConfig;
use schemars::{JsonSchema, Schema, SchemaGenerator, json_schema};
use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};
use std::borrow::Cow;

/// [`FitConfig`] as parameters: every field optional, defaulting to the library's default.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct FitSettings(pub FitConfig);

/// The JSON-schema type word of a default value.
fn type_word(v: &Value) -> &'static str {
    match v {
        Value::Bool(_) => "boolean",
        Value::Number(n) if n.is_f64() => "number",
        Value::Number(_) => "integer",
        Value::String(_) => "string",
        Value::Array(_) => "array",
        Value::Object(_) => "object",
        Value::Null => "null",
    }
}

impl JsonSchema for FitSettings {
    fn schema_name() -> Cow<'static, str> {
        "FitSettings".into()
    }

    fn json_schema(_: &mut SchemaGenerator) -> Schema {
        let defaults = serde_json::to_value(FitConfig::default()).unwrap_or_default();
        let properties: Map<String, Value> = defaults
            .as_object()
            .into_iter()
            .flatten()
            .map(|(key, default)| {
                let mut prop = serde_json::json!({
                    "type": type_word(default),
                    "default": default,
                    "description": format!(
                        "Two-stage fit setting FitConfig.{key} (docs/MASSFIT.md; a table for lm)."
                    ),
                });
                if let (Value::Array(items), Some(obj)) = (default, prop.as_object_mut()) {
                    let item_type = items.first().map_or("number", type_word);
                    obj.insert("items".into(), serde_json::json!({ "type": item_type }));
                }
                (key.clone(), prop)
            })
            .collect();
        json_schema!({ "type": "object", "properties": properties })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hh4b_framework::params::{describe, keys};

    #[test]
    fn every_field_is_documented_with_its_default() {
        let names = keys(&schemars::schema_for!(FitSettings));
        for k in ["start_sigmas", "lm", "secondary_threshold"] {
            assert!(names.iter().any(|n| n == k), "{k} missing from {names:?}");
        }
        let docs = describe::<FitSettings>();
        let sigmas = docs.iter().find(|d| d.name == "start_sigmas").unwrap();
        assert_eq!(sigmas.type_desc, "array of number");
        assert_eq!(sigmas.default.as_deref(), Some("[15.0,8.0]"));
    }
}
