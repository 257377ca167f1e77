//! Parameters: reading them from a config table and describing them from their schema.
//!
//! Parameter structs derive `serde::Deserialize` and `schemars::JsonSchema`; their doc
//! comments become the help text of `hh4b describe`, and their field names are the only keys
//! a config may use (a misspelt key is an error that suggests the nearest valid one).

use crate::error::did_you_mean;
use schemars::{JsonSchema, Schema};
use serde::de::DeserializeOwned;
use serde_json::Value;

/// One parameter as `hh4b describe` shows it.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamDoc {
    /// Key in the config.
    pub name: String,
    /// Its type in words (`number`, `string`, `array of string`, `"fail" | "skip_event"`).
    pub type_desc: String,
    /// Default value as TOML-ish text, if the key may be omitted.
    pub default: Option<String>,
    /// Whether the key must be given.
    pub required: bool,
    /// The doc comment of the field.
    pub doc: String,
}

/// The documented parameters of `T`, in declaration order.
pub fn describe<T: JsonSchema>() -> Vec<ParamDoc> {
    describe_schema(&schemars::schema_for!(T))
}

/// The documented parameters of a parameter schema.
pub fn describe_schema(schema: &Schema) -> Vec<ParamDoc> {
    let root = schema.as_value();
    let required: Vec<&str> = root
        .get("required")
        .and_then(Value::as_array)
        .map(|a| a.iter().filter_map(Value::as_str).collect())
        .unwrap_or_default();
    let Some(props) = root.get("properties").and_then(Value::as_object) else {
        return Vec::new();
    };
    props
        .iter()
        .map(|(name, prop)| ParamDoc {
            name: name.clone(),
            type_desc: type_desc(prop, root),
            default: prop.get("default").map(value_text),
            required: required.contains(&name.as_str()),
            doc: prop
                .get("description")
                .and_then(Value::as_str)
                .unwrap_or("")
                .replace('\n', " "),
        })
        .collect()
}

/// The keys a parameter schema allows.
pub fn keys(schema: &Schema) -> Vec<String> {
    schema
        .as_value()
        .get("properties")
        .and_then(Value::as_object)
        .map(|p| p.keys().cloned().collect())
        .unwrap_or_default()
}

/// The keys a parameter schema marks as input paths ([`crate::anchors::PATH_MARK`]).
pub fn path_keys(schema: &Schema) -> Vec<String> {
    schema
        .as_value()
        .get("properties")
        .and_then(Value::as_object)
        .map(|p| {
            p.iter()
                .filter(|(_, prop)| prop.get(crate::anchors::PATH_MARK) == Some(&Value::Bool(true)))
                .map(|(k, _)| k.clone())
                .collect()
        })
        .unwrap_or_default()
}

/// Reads parameters of type `T` from a config table.
///
/// Returns every problem found: unknown keys (with suggestions), then type errors.
pub fn parse<T: DeserializeOwned + JsonSchema>(table: &toml::Table) -> Result<T, Vec<String>> {
    let schema = schemars::schema_for!(T);
    let allowed = keys(&schema);
    let unknown: Vec<String> = table
        .keys()
        .filter(|k| !allowed.iter().any(|a| a == *k))
        .map(|k| {
            format!(
                "unknown parameter '{k}'{}",
                did_you_mean(k, allowed.iter().map(String::as_str))
            )
        })
        .collect();
    if !unknown.is_empty() {
        return Err(unknown);
    }
    toml::Value::Table(table.clone())
        .try_into::<T>()
        .map_err(|e| vec![e.message().trim().to_string()])
}

fn type_desc(prop: &Value, root: &Value) -> String {
    if let Some(r) = prop.get("$ref").and_then(Value::as_str) {
        let name = r.rsplit('/').next().unwrap_or(r);
        return root
            .get("$defs")
            .and_then(|d| d.get(name))
            .map(|def| type_desc(def, root))
            .unwrap_or_else(|| name.to_string());
    }
    if let Some(values) = prop.get("enum").and_then(Value::as_array) {
        return values
            .iter()
            .map(value_text)
            .collect::<Vec<_>>()
            .join(" | ");
    }
    if let Some(c) = prop.get("const") {
        return value_text(c);
    }
    for key in ["oneOf", "anyOf"] {
        if let Some(alts) = prop.get(key).and_then(Value::as_array) {
            return alts
                .iter()
                .map(|a| type_desc(a, root))
                .collect::<Vec<_>>()
                .join(" | ");
        }
    }
    let base = match prop.get("type") {
        Some(Value::String(t)) => t.clone(),
        Some(Value::Array(ts)) => ts
            .iter()
            .filter_map(Value::as_str)
            .filter(|t| *t != "null")
            .collect::<Vec<_>>()
            .join(" | "),
        _ => "any".to_string(),
    };
    match (base.as_str(), prop.get("items")) {
        ("array", Some(items)) => format!("array of {}", type_desc(items, root)),
        _ => base,
    }
}

fn value_text(v: &Value) -> String {
    match v {
        Value::String(s) => format!("\"{s}\""),
        Value::Null => "none".to_string(),
        other => other.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Parameters of a test module.
    #[derive(serde::Deserialize, serde::Serialize, JsonSchema)]
    #[serde(deny_unknown_fields)]
    struct P {
        /// Cone radius.
        radius: f64,
        /// Minimum jet pT in GeV.
        #[serde(default = "default_pt")]
        pt_min: f64,
        /// Optional |eta| cut.
        #[serde(default)]
        eta_max: Option<f64>,
        /// An input file.
        #[serde(default)]
        #[schemars(extend("x-path" = true))]
        table: Option<String>,
    }
    fn default_pt() -> f64 {
        20.0
    }

    #[test]
    fn describes_types_defaults_and_docs() {
        let docs = describe::<P>();
        let radius = docs.iter().find(|d| d.name == "radius").unwrap();
        assert!(radius.required);
        assert_eq!(radius.type_desc, "number");
        assert_eq!(radius.doc, "Cone radius.");
        let pt = docs.iter().find(|d| d.name == "pt_min").unwrap();
        assert_eq!(pt.default.as_deref(), Some("20.0"));
        assert!(!pt.required);
        let eta = docs.iter().find(|d| d.name == "eta_max").unwrap();
        assert_eq!(eta.type_desc, "number");
    }

    #[test]
    fn input_paths_are_marked_in_the_schema() {
        assert_eq!(path_keys(&schemars::schema_for!(P)), ["table"]);
    }

    #[test]
    fn unknown_keys_suggest_and_types_are_checked() {
        let table: toml::Table = toml::from_str("radus = 0.4").unwrap();
        let err = parse::<P>(&table).err().unwrap();
        assert_eq!(
            err,
            vec!["unknown parameter 'radus' (did you mean 'radius'?)"]
        );
        let table: toml::Table = toml::from_str("radius = \"wide\"").unwrap();
        let err = parse::<P>(&table).err().unwrap();
        assert!(err[0].contains("invalid type"), "{err:?}");
        let table: toml::Table = toml::from_str("radius = 0.4").unwrap();
        let p = parse::<P>(&table).unwrap();
        assert_eq!((p.radius, p.pt_min, p.eta_max), (0.4, 20.0, None));
    }
}
