//! The one rule for relative paths.
//!
//! - A relative path **written in a file** (a job or pass config, a workflow's pass list, a
//!   samples file) is relative to the folder of that file, as in Cargo manifests: a config
//!   finds its models and inputs wherever it is run from.
//! - A relative path **given on the command line** (the config itself, `--out`, a value set
//!   with `-s`) is relative to the working directory, as in every shell command.
//! - **Outputs** go under the job's output directory: `--out`, or `out/<name>` in the working
//!   directory. It is made absolute once, when the job starts, so `{workflow}` and `{out}`
//!   stand for an absolute path and no later step can re-anchor it.
//!
//! Module parameters that are input paths say so in their schema ([`PATH_MARK`]); the job
//! builder resolves them by this rule before the module sees them, so a module opens the
//! absolute path it is given.

use std::path::{Path, PathBuf};

/// The schema extension that marks a parameter (a string, or an array of strings) as an input
/// path: `#[schemars(extend("x-path" = true))]`.
pub const PATH_MARK: &str = "x-path";

/// Where the relative paths of one config are anchored.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Anchors {
    /// The folder of the config file (the working directory for a config given as text).
    pub config_dir: PathBuf,
    /// The working directory: values set with `-s` are relative to it.
    pub working_dir: PathBuf,
    /// The keys set with `-s` (`modules.sophon.model`, `source`), whose values come from the
    /// command line.
    pub overridden: Vec<String>,
}

/// The working directory, or "." if it cannot be read (then every path stays as written).
pub fn working_dir() -> PathBuf {
    std::env::current_dir().unwrap_or_else(|_| PathBuf::from("."))
}

/// `path` made absolute against the working directory (no symlinks are resolved).
pub fn absolute(path: &Path) -> PathBuf {
    std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf())
}

/// `path` as the user would type it from the working directory: relative when it lies under
/// it, absolute otherwise (for messages such as `report: out/jetfree/report.md`).
pub fn shown(path: &Path) -> PathBuf {
    path.strip_prefix(working_dir())
        .map(Path::to_path_buf)
        .unwrap_or_else(|_| path.to_path_buf())
}

impl Anchors {
    /// A config given as text: everything is relative to the working directory.
    pub fn working() -> Anchors {
        let here = working_dir();
        Anchors {
            config_dir: here.clone(),
            working_dir: here,
            overridden: Vec::new(),
        }
    }

    /// A config read from `file`, with the `-s key=value` assignments applied to it.
    pub fn of_file<'a>(file: &Path, assignments: impl IntoIterator<Item = &'a str>) -> Anchors {
        let dir = absolute(file)
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_else(working_dir);
        Anchors {
            config_dir: dir,
            working_dir: working_dir(),
            overridden: assignments
                .into_iter()
                .filter_map(|a| a.split_once('=').map(|(k, _)| k.trim().to_string()))
                .collect(),
        }
    }

    /// The folder a value under `key` (`modules.sophon.model`) is relative to.
    pub fn base_for(&self, key: &str) -> &Path {
        let from_command_line = self
            .overridden
            .iter()
            .any(|o| key == o || (key.starts_with(o.as_str()) && key[o.len()..].starts_with('.')));
        match from_command_line {
            true => &self.working_dir,
            false => &self.config_dir,
        }
    }

    /// The value under `key` resolved: unchanged when absolute or empty, else joined to its base.
    pub fn resolve(&self, key: &str, value: &str) -> String {
        if value.is_empty() || Path::new(value).is_absolute() {
            return value.to_string();
        }
        self.base_for(key).join(value).display().to_string()
    }

    /// A module's parameter table with its input paths (`path_keys`) resolved; `prefix` is the
    /// table's key (`modules.sophon`, `source`). Strings and arrays of strings are resolved;
    /// values of any other type are left for the parameter check to refuse.
    pub fn resolve_table(
        &self,
        prefix: &str,
        table: &toml::Table,
        path_keys: &[String],
    ) -> toml::Table {
        let mut table = table.clone();
        for key in path_keys {
            let full = format!("{prefix}.{key}");
            match table.get_mut(key) {
                Some(toml::Value::String(s)) => *s = self.resolve(&full, s),
                Some(toml::Value::Array(items)) => {
                    for item in items {
                        if let toml::Value::String(s) = item {
                            *s = self.resolve(&full, s);
                        }
                    }
                }
                _ => {}
            }
        }
        table
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn anchors() -> Anchors {
        Anchors {
            config_dir: PathBuf::from("/repo/configs/jetfree"),
            working_dir: PathBuf::from("/home/user"),
            overridden: vec!["modules.sophon.model".into(), "source".into()],
        }
    }

    #[test]
    fn file_values_follow_the_file_and_command_line_values_the_working_directory() {
        let a = anchors();
        assert_eq!(
            a.resolve("modules.part.data_config", "../../models/c.yaml"),
            "/repo/configs/jetfree/../../models/c.yaml"
        );
        assert_eq!(
            a.resolve("modules.sophon.model", "../shared/s.onnx"),
            "/home/user/../shared/s.onnx"
        );
        // A whole table set with -s: its paths are the command line's too.
        assert_eq!(
            a.resolve("source.files", "in.parquet"),
            "/home/user/in.parquet"
        );
        // A key that only starts like an overridden one is not it.
        assert_eq!(
            a.resolve("modules.sophon.model_b", "m.onnx"),
            "/repo/configs/jetfree/m.onnx"
        );
        assert_eq!(a.resolve("modules.x.file", "/abs/f"), "/abs/f");
        assert_eq!(a.resolve("modules.x.file", ""), "");
    }

    #[test]
    fn a_table_has_only_its_path_keys_resolved() {
        let table: toml::Table =
            toml::from_str("models = ['a.onnx', '/b.onnx']\nname = 'rel'\nn = 3").unwrap();
        let keys = vec!["models".to_string(), "n".to_string()];
        let t = anchors().resolve_table("modules.part", &table, &keys);
        assert_eq!(
            t["models"].as_array().unwrap()[0].as_str(),
            Some("/repo/configs/jetfree/a.onnx")
        );
        assert_eq!(t["models"].as_array().unwrap()[1].as_str(), Some("/b.onnx"));
        assert_eq!(t["name"].as_str(), Some("rel"));
        assert_eq!(t["n"].as_integer(), Some(3));
    }

    #[test]
    fn overridden_keys_are_read_from_the_assignments() {
        let a = Anchors::of_file(
            Path::new("/repo/configs/a.toml"),
            ["modules.s.model = x", "process.threads=1", "bad"],
        );
        assert_eq!(a.config_dir, PathBuf::from("/repo/configs"));
        assert_eq!(a.overridden, ["modules.s.model", "process.threads"]);
    }
}
