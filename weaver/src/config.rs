//! A weaver data config (YAML): `selection`, `new_variables`, `inputs`, `labels`, `observers`.
//!
//! Defaults are weaver-core's: a variable written as a bare name or `[name, null]` is fed raw
//! (no centring, scaling or clipping); otherwise `[name, center, scale = 1, min = -5, max = 5,
//! pad_value = 0]`. `pad_mode` defaults to `constant`. Every expression is parsed when the
//! config is read, so an unsupported one is an error naming its variable before any event.

use crate::expr::{Expr, ParseError, parse};
use crate::transform::{PadMode, VarTransform};
use serde_yaml_ng::Value;
use std::path::Path;

/// Why a data config could not be read.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read or is not YAML.
    #[error("data config '{path}': {message}")]
    File {
        /// The file (or `<string>`).
        path: String,
        /// What went wrong.
        message: String,
    },
    /// A section or entry is malformed.
    #[error("data config: {place}: {message}")]
    Entry {
        /// Where (`inputs.pf_features.vars[3]`).
        place: String,
        /// What is wrong.
        message: String,
    },
    /// An expression that cannot be parsed or uses something unsupported.
    #[error("data config: new_variable '{variable}': {source}")]
    Expression {
        /// The variable (or `selection`, `labels.<name>`).
        variable: String,
        /// The parse error.
        source: ParseError,
    },
    /// New variables that depend on each other in a cycle.
    #[error("data config: new_variable '{0}' depends on itself")]
    Cycle(String),
}

/// One model input: a group of variables padded to a common length.
#[derive(Debug, Clone, PartialEq)]
pub struct InputGroup {
    /// The model input name (`pf_features`).
    pub name: String,
    /// Particles per event after truncation and padding; `None` for per-event inputs.
    pub length: Option<usize>,
    /// How events with fewer particles are padded.
    pub pad_mode: PadMode,
    /// The variables, in channel order.
    pub vars: Vec<VarTransform>,
}

/// The `labels` section.
#[derive(Debug, Clone, PartialEq)]
pub enum Labels {
    /// No labels section.
    None,
    /// `type: simple`: one 0/1 column per class.
    Simple(Vec<String>),
    /// `type: custom`: label names and their expressions.
    Custom(Vec<(String, Expr)>),
}

/// A parsed weaver data config.
#[derive(Debug, Clone, PartialEq)]
pub struct DataConfig {
    /// The training selection, if any (not applied at inference).
    pub selection: Option<Expr>,
    /// `new_variables` in file order.
    pub new_variables: Vec<(String, Expr)>,
    /// The model inputs in file order.
    pub inputs: Vec<InputGroup>,
    /// The labels.
    pub labels: Labels,
    /// Columns carried along for analysis.
    pub observers: Vec<String>,
}

impl DataConfig {
    /// Reads the config at `path`.
    pub fn from_path(path: &Path) -> Result<DataConfig, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|e| ConfigError::File {
            path: path.display().to_string(),
            message: format!("cannot read: {e}"),
        })?;
        Self::parse(&text, &path.display().to_string())
    }

    /// Reads a config from YAML text.
    pub fn from_yaml_str(text: &str) -> Result<DataConfig, ConfigError> {
        Self::parse(text, "<string>")
    }

    fn parse(text: &str, origin: &str) -> Result<DataConfig, ConfigError> {
        let root: Value = serde_yaml_ng::from_str(text).map_err(|e| ConfigError::File {
            path: origin.to_string(),
            message: format!("not valid YAML: {e}"),
        })?;
        let section = |name: &str| root.get(name).filter(|v| !v.is_null());
        let selection = match section("selection") {
            Some(v) => Some(expression("selection", v)?),
            None => None,
        };
        let mut new_variables = Vec::new();
        for (name, value) in mapping("new_variables", section("new_variables"))? {
            new_variables.push((name.clone(), expression(&name, value)?));
        }
        let mut inputs = Vec::new();
        for (name, value) in mapping("inputs", section("inputs"))? {
            inputs.push(input_group(&name, value)?);
        }
        let config = DataConfig {
            selection,
            new_variables,
            inputs,
            labels: labels(section("labels"))?,
            observers: names("observers", section("observers"))?,
        };
        config.check_cycles()?;
        Ok(config)
    }

    /// The expression of new variable `name`, if it is one.
    pub fn new_variable(&self, name: &str) -> Option<&Expr> {
        self.new_variables
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, e)| e)
    }

    /// The input group called `name`.
    pub fn input(&self, name: &str) -> Option<&InputGroup> {
        self.inputs.iter().find(|g| g.name == name)
    }

    /// The input columns (names that are not new variables) that `variables` need, directly
    /// or through new variables, in order of first use.
    pub fn required_columns<'a>(
        &'a self,
        variables: impl IntoIterator<Item = &'a str>,
    ) -> Vec<String> {
        let mut out = Vec::new();
        let mut seen = std::collections::HashSet::new();
        let mut stack: Vec<&str> = variables.into_iter().collect();
        stack.reverse();
        while let Some(name) = stack.pop() {
            if !seen.insert(name) {
                continue;
            }
            match self.new_variable(name) {
                Some(expr) => stack.extend(expr.variables().into_iter().rev()),
                None => out.push(name.to_string()),
            }
        }
        out
    }

    fn check_cycles(&self) -> Result<(), ConfigError> {
        // Depth-first search with three states: 0 unvisited, 1 on the stack, 2 done.
        fn visit<'a>(
            c: &'a DataConfig,
            name: &'a str,
            state: &mut std::collections::HashMap<&'a str, u8>,
        ) -> Result<(), ConfigError> {
            match state.get(name) {
                Some(2) => return Ok(()),
                Some(1) => return Err(ConfigError::Cycle(name.to_string())),
                _ => {}
            }
            let Some(expr) = c.new_variable(name) else {
                return Ok(());
            };
            state.insert(name, 1);
            for v in expr.variables() {
                visit(c, v, state)?;
            }
            state.insert(name, 2);
            Ok(())
        }
        let mut state = std::collections::HashMap::new();
        for (name, _) in &self.new_variables {
            visit(self, name, &mut state)?;
        }
        Ok(())
    }
}

fn entry(place: impl Into<String>, message: impl Into<String>) -> ConfigError {
    ConfigError::Entry {
        place: place.into(),
        message: message.into(),
    }
}

fn expression(variable: &str, value: &Value) -> Result<Expr, ConfigError> {
    let text = match value {
        Value::String(s) => s.clone(),
        Value::Number(n) => n.to_string(),
        Value::Bool(b) => if *b { "1" } else { "0" }.to_string(),
        _ => return Err(entry(variable, "expected an expression (a string)")),
    };
    parse(&text).map_err(|source| ConfigError::Expression {
        variable: variable.to_string(),
        source,
    })
}

/// The entries of a mapping section, keys as strings; an absent section is empty.
fn mapping<'a>(
    place: &str,
    value: Option<&'a Value>,
) -> Result<Vec<(String, &'a Value)>, ConfigError> {
    let Some(value) = value else {
        return Ok(Vec::new());
    };
    let map = value
        .as_mapping()
        .ok_or_else(|| entry(place, "expected a mapping of names"))?;
    map.iter()
        .map(|(k, v)| match k {
            Value::String(s) => Ok((s.clone(), v)),
            _ => Err(entry(place, format!("key {k:?} is not a name"))),
        })
        .collect()
}

fn names(place: &str, value: Option<&Value>) -> Result<Vec<String>, ConfigError> {
    let Some(value) = value else {
        return Ok(Vec::new());
    };
    let seq = value
        .as_sequence()
        .ok_or_else(|| entry(place, "expected a list of names"))?;
    seq.iter()
        .enumerate()
        .map(|(i, v)| {
            v.as_str()
                .map(str::to_string)
                .ok_or_else(|| entry(format!("{place}[{i}]"), "expected a name"))
        })
        .collect()
}

fn input_group(name: &str, value: &Value) -> Result<InputGroup, ConfigError> {
    let place = format!("inputs.{name}");
    let length = match value.get("length") {
        None | Some(Value::Null) => None,
        Some(v) => Some(
            v.as_u64()
                .filter(|&l| l > 0)
                .ok_or_else(|| entry(format!("{place}.length"), "expected a positive integer"))?
                as usize,
        ),
    };
    let pad_mode = match value.get("pad_mode").and_then(Value::as_str) {
        None | Some("constant") => PadMode::Constant,
        Some("wrap") => PadMode::Wrap,
        Some(other) => {
            return Err(entry(
                format!("{place}.pad_mode"),
                format!("'{other}' is not one of wrap, constant"),
            ));
        }
    };
    let vars = value
        .get("vars")
        .and_then(Value::as_sequence)
        .ok_or_else(|| entry(&place, "expected 'vars', a list"))?;
    let vars = vars
        .iter()
        .enumerate()
        .map(|(i, v)| variable(&format!("{place}.vars[{i}]"), v))
        .collect::<Result<Vec<_>, _>>()?;
    if vars.is_empty() {
        return Err(entry(&place, "'vars' is empty"));
    }
    Ok(InputGroup {
        name: name.to_string(),
        length,
        pad_mode,
        vars,
    })
}

/// `name` or `[name, center, scale, min, max, pad_value]` with weaver's defaults.
fn variable(place: &str, value: &Value) -> Result<VarTransform, ConfigError> {
    let items: Vec<&Value> = match value {
        Value::String(_) => vec![value],
        Value::Sequence(s) if !s.is_empty() && s.len() <= 6 => s.iter().collect(),
        _ => {
            return Err(entry(
                place,
                "expected a name or [name, center, scale, min, max, pad_value]",
            ));
        }
    };
    let name = items[0]
        .as_str()
        .ok_or_else(|| entry(place, "the first entry must be the variable name"))?;
    let number = |k: usize, what: &str| -> Result<Option<f64>, ConfigError> {
        match items.get(k) {
            None | Some(Value::Null) => Ok(None),
            Some(v) => v
                .as_f64()
                .map(Some)
                .ok_or_else(|| entry(place, format!("{what} of '{name}' is not a number"))),
        }
    };
    let defaults = VarTransform::raw(name);
    Ok(VarTransform {
        name: name.to_string(),
        center: number(1, "center")?,
        scale: number(2, "scale")?.unwrap_or(defaults.scale),
        min: number(3, "min")?.unwrap_or(defaults.min),
        max: number(4, "max")?.unwrap_or(defaults.max),
        pad_value: number(5, "pad_value")?.unwrap_or(defaults.pad_value),
    })
}

fn labels(value: Option<&Value>) -> Result<Labels, ConfigError> {
    let Some(value) = value else {
        return Ok(Labels::None);
    };
    let kind = value
        .get("type")
        .and_then(Value::as_str)
        .unwrap_or("simple");
    match kind {
        "simple" => Ok(Labels::Simple(names("labels.value", value.get("value"))?)),
        "custom" => {
            let mut out = Vec::new();
            for (name, v) in mapping("labels.value", value.get("value"))? {
                out.push((name.clone(), expression(&format!("labels.{name}"), v)?));
            }
            Ok(Labels::Custom(out))
        }
        other => Err(entry(
            "labels.type",
            format!("'{other}' is not one of simple, custom"),
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_inputs_with_weavers_defaults() {
        let c = DataConfig::from_yaml_str(
            "new_variables:\n  m: ak.ones_like(e)\ninputs:\n  pf:\n    length: 4\n    pad_mode: wrap\n    vars:\n      - [a, 1.7, 0.7]\n      - [b, null]\n      - c\n      - [d, 0, 1, 0, 1, 9]\n  mask:\n    length: 4\n    vars: [[m, null]]\n",
        )
        .unwrap();
        let pf = c.input("pf").unwrap();
        assert_eq!((pf.length, pf.pad_mode), (Some(4), PadMode::Wrap));
        let v = &pf.vars;
        assert_eq!(
            (v[0].center, v[0].scale, v[0].min, v[0].max, v[0].pad_value),
            (Some(1.7), 0.7, -5.0, 5.0, 0.0)
        );
        assert_eq!(v[1], VarTransform::raw("b"));
        assert_eq!(v[2], VarTransform::raw("c"));
        assert_eq!(
            (v[3].center, v[3].scale, v[3].min, v[3].max, v[3].pad_value),
            (Some(0.0), 1.0, 0.0, 1.0, 9.0)
        );
        assert_eq!(c.input("mask").unwrap().pad_mode, PadMode::Constant);
        assert_eq!(c.required_columns(["a", "m", "b"]), vec!["a", "e", "b"]);
    }

    #[test]
    fn bad_configs_name_the_place() {
        let err = |yaml: &str| DataConfig::from_yaml_str(yaml).unwrap_err().to_string();
        assert!(
            err("new_variables:\n  x: np.argsort(y)\n")
                .contains("new_variable 'x': the function 'np.argsort' is not supported")
        );
        assert!(err("new_variables:\n  x: y\n  y: x + 1\n").contains("depends on itself"));
        assert!(
            err("inputs:\n  pf:\n    pad_mode: edge\n    vars: [a]\n")
                .contains("inputs.pf.pad_mode: 'edge'")
        );
        assert!(
            err("inputs:\n  pf:\n    vars: [[a, x]]\n")
                .contains("inputs.pf.vars[0]: center of 'a' is not a number")
        );
        assert!(
            err("inputs:\n  pf:\n    length: -1\n    vars: [a]\n").contains("inputs.pf.length")
        );
        assert!(err("inputs: [\n").contains("not valid YAML"));
    }

    /// The paper's config from ../shared (absent outside the project's checkout: skipped).
    #[test]
    fn parses_the_papers_config() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../shared/reference/hh4b_138cls_weaver_data_config.yaml");
        if !path.exists() {
            eprintln!("skipped: {} is absent", path.display());
            return;
        }
        let c = DataConfig::from_path(&path).unwrap();
        let f = c.input("pf_features").unwrap();
        assert_eq!(
            (f.length, f.pad_mode, f.vars.len()),
            (Some(256), PadMode::Wrap, 19)
        );
        assert_eq!(f.vars[4].name, "part_deltaR");
        assert_eq!((f.vars[4].center, f.vars[4].scale), (Some(0.2), 4.0));
        assert_eq!(c.input("pf_vectors").unwrap().vars.len(), 4);
        assert_eq!(c.input("pf_mask").unwrap().pad_mode, PadMode::Constant);
        let Labels::Custom(labels) = &c.labels else {
            panic!("{:?}", c.labels)
        };
        assert_eq!(labels[0].0, "truth_label");
        assert_eq!(
            c.observers,
            vec!["pass_selection", "pass_4j3b_selection", "process_index"]
        );
        let names: Vec<&str> = f.vars.iter().map(|v| v.name.as_str()).collect();
        let columns = c.required_columns(names);
        for col in [
            "part_px",
            "part_py",
            "part_energy",
            "pfcand_sum_pt",
            "pfcand_sum_energy",
            "part_pid",
            "part_charge",
            "part_d0val",
            "part_deta",
            "part_eta",
        ] {
            assert!(
                columns.contains(&col.to_string()),
                "{col} missing from {columns:?}"
            );
        }
        assert!(
            !columns.contains(&"part_pt".to_string()),
            "part_pt is a new variable"
        );
    }
}
