//! The job configuration (TOML): `[process]`, `[source]`, `[modules.LABEL]`, `[paths]`,
//! `[endpaths]`.
//!
//! This file only reads the text into typed pieces and applies `-s key.path=value`
//! overrides; [`crate::job`] checks that the pieces fit together.

use crate::anchors::Anchors;
use crate::error::{ConfigError, FrameworkError, did_you_mean};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// What to do when a module fails on one event.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum OnError {
    /// Stop the job with the error (the default).
    #[default]
    Fail,
    /// Drop the event from every path, count it in the reports, and go on.
    SkipEvent,
}

/// The `[process]` table.
#[derive(Debug, Clone, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ProcessConfig {
    /// Name of the job; the default output directory is `out/<name>`.
    pub name: String,
    /// The job's cores: worker threads shared by the framework and every module's parallel
    /// loop; 0 means the cores this process may use (affinity, cgroup quota,
    /// `SLURM_CPUS_PER_TASK`).
    #[serde(default = "default_threads")]
    pub threads: usize,
    /// Events per batch read from the source.
    #[serde(default = "default_batch_size")]
    pub batch_size: usize,
    /// Stop after this many events (all when omitted).
    #[serde(default)]
    pub max_events: Option<u64>,
    /// What to do when a module fails on one event.
    #[serde(default)]
    pub on_error: OnError,
}

fn default_threads() -> usize {
    1
}

fn default_batch_size() -> usize {
    1024
}

/// A module as configured: its label, type, parameters and the framework's own keys.
#[derive(Debug, Clone, PartialEq)]
pub struct ModuleConfig {
    /// Label (the key under `[modules]`, or `source`).
    pub label: String,
    /// Type name (`type = "..."`).
    pub type_name: String,
    /// Its parameters, with the framework's own keys (`select_events` for analyzers and
    /// outputs, `columns` for outputs) still among them.
    pub params: toml::Table,
}

/// The keys the framework itself reads from a module's table, documented for
/// `hh4b describe` beside the module's own parameters: `select_events` (analyzers and
/// outputs), `columns` (outputs), `rename` and `cast` (sources).
pub fn framework_keys(kind: crate::module::ModuleKind) -> Vec<crate::params::ParamDoc> {
    use crate::module::ModuleKind;
    let key = |name: &str, type_desc: &str, default: &str, doc: &str| crate::params::ParamDoc {
        name: name.into(),
        type_desc: type_desc.into(),
        default: Some(default.into()),
        required: false,
        doc: doc.into(),
    };
    let mut keys = Vec::new();
    if matches!(kind, ModuleKind::Analyzer | ModuleKind::Output) {
        keys.push(key(
            "select_events",
            "array of string",
            "[]",
            "Only events that passed any of these paths (all events if empty).",
        ));
    }
    if kind == ModuleKind::Output {
        keys.push(key(
            "columns",
            "array of string",
            "all",
            "Columns to write: names or globs (part_*, ak4.*), in this order.",
        ));
    }
    if kind == ModuleKind::Source {
        keys.push(key(
            "rename",
            "table of string",
            "{}",
            "New column names: { new = \"source column\" } (any source).",
        ));
        keys.push(key(
            "cast",
            "table of string",
            "{}",
            "Column types after renaming: { column = \"int32\" }; lists cast their items.",
        ));
    }
    keys
}

/// The keys the framework reads from an analyzer's or output's table.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct EndModuleKeys {
    /// Only events that passed any of these paths (all events if empty).
    pub select_events: Vec<String>,
    /// Outputs: the columns to write, as names or globs (`part_*`, `ak4.*`); all if `None`.
    pub columns: Option<Vec<String>>,
}

impl ModuleConfig {
    /// Takes the framework's keys out of the parameters of an analyzer (`select_events`) or
    /// an output (`select_events`, `columns`).
    pub fn take_end_module_keys(&mut self, output: bool) -> Result<EndModuleKeys, Vec<String>> {
        let mut errors = Vec::new();
        let select_events = match self.params.remove("select_events") {
            None => Vec::new(),
            Some(v) => string_list(v).unwrap_or_else(|| {
                errors.push("select_events must be an array of path names".to_string());
                Vec::new()
            }),
        };
        let columns = match output.then(|| self.params.remove("columns")).flatten() {
            None => None,
            Some(v) => Some(string_list(v).unwrap_or_else(|| {
                errors.push("columns must be an array of names or globs".to_string());
                Vec::new()
            })),
        };
        match errors.is_empty() {
            true => Ok(EndModuleKeys {
                select_events,
                columns,
            }),
            false => Err(errors),
        }
    }
}

/// The keys the framework reads from the `[source]` table: the schema mapping that any
/// source's columns go through (`crate::mapping`).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SourceKeys {
    /// New name → the source's column (`rename = { part_pt = "Particle_PT" }`), in order.
    pub rename: Vec<(String, String)>,
    /// Column, after renaming → type name (`cast = { n = "int32" }`), in order.
    pub cast: Vec<(String, String)>,
}

impl SourceKeys {
    /// Whether it changes nothing.
    pub fn is_empty(&self) -> bool {
        self.rename.is_empty() && self.cast.is_empty()
    }
}

impl ModuleConfig {
    /// Takes the framework's keys (`rename`, `cast`) out of the parameters of a source.
    pub fn take_source_keys(&mut self) -> Result<SourceKeys, Vec<String>> {
        let mut errors = Vec::new();
        let mut table = |key: &str, what: &str| match self.params.remove(key) {
            None => Vec::new(),
            Some(v) => string_table(v).unwrap_or_else(|| {
                errors.push(format!("{key} must be a table of {what}"));
                Vec::new()
            }),
        };
        let keys = SourceKeys {
            rename: table("rename", "new names = \"source column\""),
            cast: table("cast", "columns = \"type\" (int32, float32, ...)"),
        };
        match errors.is_empty() {
            true => Ok(keys),
            false => Err(errors),
        }
    }
}

/// A named, ordered list of module labels.
#[derive(Debug, Clone, PartialEq)]
pub struct PathConfig {
    /// Path name; its trigger result is the column `path.<name>`.
    pub name: String,
    /// Module labels in order; `!label` inverts a filter.
    pub modules: Vec<String>,
}

/// A whole job configuration.
#[derive(Debug, Clone)]
pub struct Config {
    /// The `[process]` table.
    pub process: ProcessConfig,
    /// The `[source]` table.
    pub source: ModuleConfig,
    /// The `[modules.LABEL]` tables in the order written.
    pub modules: Vec<ModuleConfig>,
    /// `[paths]` in the order written.
    pub paths: Vec<PathConfig>,
    /// `[endpaths]` in the order written.
    pub endpaths: Vec<PathConfig>,
    /// `[analysis]`, which the framework does not read: the application's end-of-job steps
    /// (the named SQL queries of `hh4b run`).
    pub analysis: Option<toml::Table>,
    /// Where its relative input paths point ([`crate::anchors`]).
    pub anchors: Anchors,
}

const SECTIONS: [&str; 6] = [
    "process", "source", "modules", "paths", "endpaths", "analysis",
];

/// Labels the framework itself uses for column names.
pub const RESERVED_LABELS: [&str; 2] = ["path", "source"];

impl Config {
    /// Reads a config file and applies `-s key.path=value` overrides.
    pub fn load(path: &Path, overrides: &[String]) -> Result<Config, FrameworkError> {
        let mut doc = read_toml(path)?;
        for o in overrides {
            apply_override(&mut doc, o).map_err(|m| config_error(&format!("-s {o}"), m))?;
        }
        let mut config = Config::from_table(doc)?;
        config.anchors = Anchors::of_file(path, overrides.iter().map(String::as_str));
        Ok(config)
    }

    /// Reads a config from TOML text.
    pub fn from_toml_str(text: &str) -> Result<Config, FrameworkError> {
        let doc: toml::Table = toml::from_str(text).map_err(|e| {
            config_error(
                "config",
                format!("not valid TOML: {}", e.to_string().trim()),
            )
        })?;
        Config::from_table(doc)
    }

    /// Reads a config from a parsed TOML document, reporting every problem at once. Its
    /// relative paths are relative to the working directory until `anchors` is set.
    pub fn from_table(mut doc: toml::Table) -> Result<Config, FrameworkError> {
        let mut errors = Vec::new();
        for key in doc.keys() {
            if !SECTIONS.contains(&key.as_str()) {
                errors.push(ConfigError::new(
                    "config",
                    format!("unknown section '{key}'{}", did_you_mean(key, SECTIONS)),
                ));
            }
        }
        let process = match doc.remove("process") {
            Some(toml::Value::Table(t)) => match crate::params::parse::<ProcessConfig>(&t) {
                Ok(p) => Some(p),
                Err(msgs) => {
                    errors.extend(msgs.into_iter().map(|m| ConfigError::new("[process]", m)));
                    None
                }
            },
            _ => {
                errors.push(ConfigError::new(
                    "config",
                    "missing [process] table (name = \"...\")",
                ));
                None
            }
        };
        let source = match doc.remove("source") {
            Some(toml::Value::Table(t)) => module_config("source", t, &mut errors),
            _ => {
                errors.push(ConfigError::new(
                    "config",
                    "missing [source] table (type = \"...\")",
                ));
                None
            }
        };
        let mut modules = Vec::new();
        match doc.remove("modules") {
            None => {}
            Some(toml::Value::Table(t)) => {
                for (label, value) in t {
                    let place = format!("module '{label}'");
                    if let Err(m) = check_label(&label) {
                        errors.push(ConfigError::new(&place, m));
                    }
                    match value {
                        toml::Value::Table(table) => {
                            modules.extend(module_config(&label, table, &mut errors))
                        }
                        _ => errors.push(ConfigError::new(place, "must be a table")),
                    }
                }
            }
            Some(_) => errors.push(ConfigError::new("[modules]", "must be a table of tables")),
        }
        let paths = path_list("paths", doc.remove("paths"), &mut errors);
        let endpaths = path_list("endpaths", doc.remove("endpaths"), &mut errors);
        let analysis = match doc.remove("analysis") {
            None => None,
            Some(toml::Value::Table(t)) => Some(t),
            Some(_) => {
                errors.push(ConfigError::new("[analysis]", "must be a table"));
                None
            }
        };
        match (process, source) {
            (Some(process), Some(source)) if errors.is_empty() => Ok(Config {
                process,
                source,
                modules,
                paths,
                endpaths,
                analysis,
                anchors: Anchors::working(),
            }),
            _ => Err(FrameworkError::Config(errors)),
        }
    }
}

fn config_error(place: &str, message: String) -> FrameworkError {
    FrameworkError::Config(vec![ConfigError::new(place, message)])
}

fn check_label(label: &str) -> Result<(), String> {
    if label.is_empty() || !label.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
        return Err("labels use letters, digits and '_' only".into());
    }
    if RESERVED_LABELS.contains(&label) {
        return Err(format!("'{label}' is reserved by the framework"));
    }
    Ok(())
}

fn module_config(
    label: &str,
    mut t: toml::Table,
    errors: &mut Vec<ConfigError>,
) -> Option<ModuleConfig> {
    let place = format!("module '{label}'");
    let type_name = match t.remove("type") {
        Some(toml::Value::String(s)) => s,
        _ => {
            errors.push(ConfigError::new(&place, "needs type = \"ModuleType\""));
            return None;
        }
    };
    Some(ModuleConfig {
        label: label.to_string(),
        type_name,
        params: t,
    })
}

fn string_list(v: toml::Value) -> Option<Vec<String>> {
    match v {
        toml::Value::Array(items) => items
            .into_iter()
            .map(|i| match i {
                toml::Value::String(s) => Some(s),
                _ => None,
            })
            .collect(),
        _ => None,
    }
}

fn string_table(v: toml::Value) -> Option<Vec<(String, String)>> {
    match v {
        toml::Value::Table(t) => t
            .into_iter()
            .map(|(k, v)| match v {
                toml::Value::String(s) => Some((k, s)),
                _ => None,
            })
            .collect(),
        _ => None,
    }
}

fn path_list(
    section: &str,
    value: Option<toml::Value>,
    errors: &mut Vec<ConfigError>,
) -> Vec<PathConfig> {
    let Some(value) = value else {
        return Vec::new();
    };
    let toml::Value::Table(t) = value else {
        errors.push(ConfigError::new(
            format!("[{section}]"),
            "must map names to arrays of labels",
        ));
        return Vec::new();
    };
    let mut out = Vec::new();
    for (name, v) in t {
        let place = format!("{} '{name}'", &section[..section.len() - 1]);
        if let Err(m) = check_label(&name) {
            errors.push(ConfigError::new(&place, m));
        }
        match string_list(v) {
            Some(modules) => out.push(PathConfig { name, modules }),
            None => errors.push(ConfigError::new(place, "must be an array of module labels")),
        }
    }
    out
}

/// Reads a TOML file, naming it in the error if it cannot be read or parsed.
pub fn read_toml(path: &Path) -> Result<toml::Table, FrameworkError> {
    let place = path.display().to_string();
    let text = std::fs::read_to_string(path)
        .map_err(|e| config_error(&place, format!("cannot read: {e}")))?;
    toml::from_str(&text)
        .map_err(|e| config_error(&place, format!("not valid TOML: {}", e.to_string().trim())))
}

/// Applies `key.path=value` to a TOML document; the value is read as TOML, else as a string.
pub fn apply_override(doc: &mut toml::Table, assignment: &str) -> Result<(), String> {
    let (key, raw) = assignment
        .split_once('=')
        .ok_or_else(|| "expected key.path=value".to_string())?;
    let value = toml::from_str::<toml::Table>(&format!("v = {raw}"))
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(raw.to_string()));
    let parts: Vec<&str> = key.trim().split('.').collect();
    let (last, parents) = parts.split_last().ok_or_else(|| "empty key".to_string())?;
    let mut table = doc;
    for p in parents {
        table = table
            .entry(p.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()))
            .as_table_mut()
            .ok_or_else(|| format!("'{p}' is not a table"))?;
    }
    table.insert(last.to_string(), value);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = r#"
        [process]
        name = "t"
        threads = 2
        [source]
        type = "ToySource"
        events = 10
        [modules.b]
        type = "Cut"
        [modules.a]
        type = "ParquetOutput"
        select_events = ["p"]
        columns = ["x*"]
        [paths]
        p = ["b"]
        [endpaths]
        e = ["a"]
    "#;

    #[test]
    fn reads_sections_in_order() {
        let c = Config::from_toml_str(TEXT).unwrap();
        assert_eq!(c.process.threads, 2);
        assert_eq!(c.process.batch_size, 1024);
        assert_eq!(c.process.on_error, OnError::Fail);
        assert_eq!(
            c.modules
                .iter()
                .map(|m| m.label.as_str())
                .collect::<Vec<_>>(),
            ["b", "a"]
        );
        assert!(!c.modules[1].params.contains_key("type"));
        let mut out = c.modules[1].clone();
        let keys = out.take_end_module_keys(true).unwrap();
        assert_eq!(keys.select_events, ["p"]);
        assert_eq!(keys.columns.as_deref(), Some(&["x*".to_string()][..]));
        assert!(out.params.is_empty());
        // An analyzer keeps a parameter of its own called `columns`.
        let mut analyzer = c.modules[1].clone();
        analyzer.take_end_module_keys(false).unwrap();
        assert!(analyzer.params.contains_key("columns"));
        assert_eq!(c.endpaths[0].modules, ["a"]);
    }

    #[test]
    fn source_keys_are_taken_out_in_order() {
        let text = "[process]\nname = 't'\n[source]\ntype = 'RootSource'\nfiles = ['a.root']\n\
                    rename = { part_pt = 'PT', b = 'A' }\ncast = { b = 'int32' }\n";
        let mut source = Config::from_toml_str(text).unwrap().source;
        let keys = source.take_source_keys().unwrap();
        assert_eq!(
            keys.rename,
            [("part_pt".into(), "PT".into()), ("b".into(), "A".into())]
        );
        assert_eq!(keys.cast, [("b".to_string(), "int32".to_string())]);
        assert_eq!(source.params.keys().collect::<Vec<_>>(), ["files"]);
        source.params.insert("cast".into(), toml::Value::Integer(3));
        let e = source.take_source_keys().unwrap_err();
        assert!(e[0].starts_with("cast must be a table"), "{e:?}");
    }

    #[test]
    fn a_label_used_twice_is_named_with_its_line() {
        let text = "[process]\nname = 't'\n[source]\ntype = 'ToySource'\n\
                    [modules.cut]\ntype = 'Cut'\n[modules.cut]\ntype = 'Cut'\n";
        let e = Config::from_toml_str(text).unwrap_err().to_string();
        assert!(
            e.contains("not valid TOML") && e.contains("duplicate key"),
            "{e}"
        );
        assert!(e.contains("line 7"), "{e}");
    }

    #[test]
    fn reports_all_problems_at_once() {
        let text = "[process]\nnam = 'x'\n[sourc]\n[modules.path]\ntype = 'X'\n";
        let FrameworkError::Config(errors) = Config::from_toml_str(text).unwrap_err() else {
            panic!()
        };
        let text: Vec<String> = errors.iter().map(|e| e.to_string()).collect();
        assert!(
            text.contains(&"config: unknown section 'sourc' (did you mean 'source'?)".into()),
            "{text:?}"
        );
        assert!(
            text.iter()
                .any(|t| t.contains("unknown parameter 'nam' (did you mean 'name'?)"))
        );
        assert!(text.iter().any(|t| t.contains("'path' is reserved")));
        assert!(text.iter().any(|t| t.contains("missing [source]")));
    }

    #[test]
    fn overrides_set_nested_values() {
        let mut doc: toml::Table = toml::from_str(TEXT).unwrap();
        apply_override(&mut doc, "process.threads=8").unwrap();
        apply_override(&mut doc, "modules.b.column=sums.pt").unwrap();
        let c = Config::from_table(doc).unwrap();
        assert_eq!(c.process.threads, 8);
        assert_eq!(c.modules[0].params["column"].as_str(), Some("sums.pt"));
        let mut doc: toml::Table = toml::from_str(TEXT).unwrap();
        assert!(apply_override(&mut doc, "process.threads").is_err());
    }
}
