//! Counters and timings gathered while processing one batch, merged in input order.

use std::time::Duration;

/// Time spent in one module during one batch.
#[derive(Debug, Default, Clone)]
pub(crate) struct Timing {
    pub calls: u64,
    pub events: u64,
    pub nanos: u64,
    /// (nanoseconds per event, events) for each call: the per-event time of a call is its
    /// time divided by the events it processed.
    pub samples: Vec<(u64, u64)>,
}

impl Timing {
    pub fn record(&mut self, elapsed: Duration, events: usize) {
        let nanos = elapsed.as_nanos() as u64;
        self.calls += 1;
        self.events += events as u64;
        self.nanos += nanos;
        if events > 0 {
            self.samples
                .push(((nanos / events as u64).max(1), events as u64));
        }
    }
}

/// Events seen by one step of a path.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub(crate) struct StepCount {
    pub visited: u64,
    pub passed: u64,
    pub errors: u64,
}

impl StepCount {
    pub fn add(&mut self, other: StepCount) {
        self.visited += other.visited;
        self.passed += other.passed;
        self.errors += other.errors;
    }
}

/// Everything counted while processing one batch.
#[derive(Debug, Default, Clone)]
pub(crate) struct BatchStats {
    pub events: u64,
    pub skipped: u64,
    /// Per node, then per end module.
    pub timing: Vec<Timing>,
    /// Source decoding done on the worker.
    pub source: Timing,
    /// Per path, per step.
    pub steps: Vec<Vec<StepCount>>,
    /// Per path: (visited, passed, errors).
    pub paths: Vec<StepCount>,
    /// Per end module: events it saw.
    pub end_events: Vec<u64>,
}
