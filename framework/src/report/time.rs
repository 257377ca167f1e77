//! The TimeReport: where the job spent its time, per module.

use super::table::Table;
use serde::{Deserialize, Serialize};

/// Time spent in one module.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct ModuleTime {
    /// Module label (`source` for the source).
    pub label: String,
    /// Module type.
    pub type_name: String,
    /// Events processed.
    pub events: u64,
    /// Calls (one per batch, more when a producer is needed again for other events).
    pub calls: u64,
    /// Total time in seconds, summed over threads.
    pub total_seconds: f64,
    /// Mean per-event time in milliseconds.
    pub mean_ms: f64,
    /// Median per-event time in milliseconds.
    pub p50_ms: f64,
    /// 99th percentile of the per-event time in milliseconds.
    pub p99_ms: f64,
    /// Largest per-event time in milliseconds.
    pub max_ms: f64,
    /// Fraction of the time of all modules spent in this one.
    pub share: f64,
}

/// Timing of a whole job.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct TimeReport {
    /// Wall-clock time of the event loop in seconds.
    pub wall_seconds: f64,
    /// Worker threads.
    pub threads: usize,
    /// Events read.
    pub events: u64,
    /// Events per wall-clock second.
    pub events_per_second: f64,
    /// Per module, the source first. Per-event times are each call's time divided by the
    /// events of the call.
    pub modules: Vec<ModuleTime>,
}

impl TimeReport {
    /// The report as an aligned table.
    pub fn render(&self) -> String {
        let mut out = format!(
            "TimeReport: {} events in {:.3} s on {} thread(s): {:.0} events/s\n\n",
            self.events, self.wall_seconds, self.threads, self.events_per_second
        );
        let mut t = Table::new(&[
            "module", "type", "events", "total s", "mean ms", "p50 ms", "p99 ms", "max ms", "share",
        ]);
        for m in &self.modules {
            t.row(vec![
                m.label.clone(),
                m.type_name.clone(),
                m.events.to_string(),
                format!("{:.3}", m.total_seconds),
                format!("{:.4}", m.mean_ms),
                format!("{:.4}", m.p50_ms),
                format!("{:.4}", m.p99_ms),
                format!("{:.4}", m.max_ms),
                format!("{:.1}%", 100.0 * m.share),
            ]);
        }
        out.push_str(&t.render());
        out
    }
}
