//! The TrigReport: how many events each path and each module on it saw, passed and failed.

use super::table::Table;
use serde::{Deserialize, Serialize};

/// Events through one module of one path.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct ModuleInPath {
    /// Module label (with `!` when the path inverts the filter).
    pub label: String,
    /// Module type.
    pub type_name: String,
    /// Events that reached the module on this path.
    pub visited: u64,
    /// Events that went on.
    pub passed: u64,
    /// Events the module (a filter) rejected.
    pub failed: u64,
    /// Events dropped because the module failed on them (`on_error = "skip_event"`).
    pub errors: u64,
}

/// Events through one path.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct PathReport {
    /// Path name.
    pub name: String,
    /// Events read.
    pub visited: u64,
    /// Events that passed every module of the path.
    pub passed: u64,
    /// Events a filter of the path rejected.
    pub failed: u64,
    /// Events dropped by errors.
    pub errors: u64,
    /// Its modules, in path order.
    pub modules: Vec<ModuleInPath>,
}

/// Events seen by an analyzer or output on an end path.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct EndModuleReport {
    /// Module label.
    pub label: String,
    /// Module type.
    pub type_name: String,
    /// Events it saw (after `select_events`).
    pub events: u64,
}

/// An input file the source left out (`on_bad_file = "skip"`), and why.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq, Eq)]
pub struct SkippedFile {
    /// The file.
    pub file: String,
    /// Why it could not be read.
    pub reason: String,
}

/// The cut-flow of a whole job.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct TrigReport {
    /// Events read from the source.
    pub events_read: u64,
    /// Events dropped because a module failed on them.
    pub events_skipped: u64,
    /// Input files left out because they could not be read; `events_read` is of the rest.
    #[serde(default)]
    pub skipped_files: Vec<SkippedFile>,
    /// Every path.
    pub paths: Vec<PathReport>,
    /// Every analyzer and output.
    pub end_modules: Vec<EndModuleReport>,
}

impl TrigReport {
    /// The report as aligned tables.
    pub fn render(&self) -> String {
        let mut out = format!(
            "TrigReport: {} events read, {} skipped on errors\n\n",
            self.events_read, self.events_skipped
        );
        if !self.skipped_files.is_empty() {
            out.push_str(&format!(
                "{} input file(s) skipped (on_bad_file = \"skip\"); their events are not counted:\n",
                self.skipped_files.len()
            ));
            for f in &self.skipped_files {
                out.push_str(&format!("  {}: {}\n", f.file, f.reason));
            }
            out.push('\n');
        }
        let mut paths = Table::new(&[
            "path",
            "visited",
            "passed",
            "failed",
            "errors",
            "efficiency",
        ]);
        for p in &self.paths {
            paths.row(vec![
                p.name.clone(),
                p.visited.to_string(),
                p.passed.to_string(),
                p.failed.to_string(),
                p.errors.to_string(),
                efficiency(p.passed, p.visited),
            ]);
        }
        out.push_str(&paths.render());
        let mut modules = Table::new(&[
            "path", "module", "type", "visited", "passed", "failed", "errors",
        ]);
        for p in &self.paths {
            for m in &p.modules {
                modules.row(vec![
                    p.name.clone(),
                    m.label.clone(),
                    m.type_name.clone(),
                    m.visited.to_string(),
                    m.passed.to_string(),
                    m.failed.to_string(),
                    m.errors.to_string(),
                ]);
            }
        }
        out.push('\n');
        out.push_str(&modules.render());
        if !self.end_modules.is_empty() {
            let mut end = Table::new(&["end-path module", "type", "events"]);
            for m in &self.end_modules {
                end.row(vec![
                    m.label.clone(),
                    m.type_name.clone(),
                    m.events.to_string(),
                ]);
            }
            out.push('\n');
            out.push_str(&end.render());
        }
        out
    }
}

/// `passed / visited` as a percentage with enough digits for tight selections.
fn efficiency(passed: u64, visited: u64) -> String {
    if visited == 0 {
        return "-".to_string();
    }
    format!("{:.4}%", 100.0 * passed as f64 / visited as f64)
}
