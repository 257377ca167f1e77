//! What a shard saves for `hh4b merge`: its counters, its timing histograms, the files its
//! outputs wrote and each part's analyzer accumulators, as bytes (bincode) so that
//! floating-point sums come back bit for bit.

use super::stats::StepCount;
use crate::error::FrameworkError;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// A module's timing over a shard: totals and the per-event histogram, as (value, count).
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub(crate) struct TimingState {
    pub calls: u64,
    pub events: u64,
    pub nanos: u64,
    pub per_event: Vec<(u64, u64)>,
}

/// One part's accumulators, per end module (`None`: not an analyzer, or nothing filled).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub(crate) struct SavedPart {
    pub part: usize,
    pub accumulators: Vec<Option<Vec<u8>>>,
}

/// Everything of a shard's run that the merge needs besides its files.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ShardState {
    pub(crate) events: u64,
    pub(crate) skipped: u64,
    pub(crate) steps: Vec<Vec<StepCount>>,
    pub(crate) paths: Vec<StepCount>,
    pub(crate) end_events: Vec<u64>,
    pub(crate) timing: Vec<TimingState>,
    pub(crate) source: TimingState,
    pub(crate) wall_seconds: f64,
    pub(crate) parts: Vec<SavedPart>,
    /// Per end module: the files an output wrote, relative to the shard's directory.
    pub(crate) outputs: Vec<Vec<PathBuf>>,
    /// Input files the source left out.
    pub(crate) skipped_files: Vec<crate::report::SkippedFile>,
}

impl ShardState {
    /// The events the shard read.
    pub fn events(&self) -> u64 {
        self.events
    }

    /// Writes it to `path` (atomically).
    pub fn write(&self, path: &Path) -> Result<PathBuf, FrameworkError> {
        let bytes = bincode::serde::encode_to_vec(self, bincode::config::standard())
            .map_err(|e| FrameworkError::Io(format!("cannot encode the shard's state: {e}")))?;
        crate::atomic_file::write_atomic(path, &bytes)
            .map_err(|e| FrameworkError::Io(format!("cannot write {}: {e}", path.display())))
    }

    /// Reads what [`ShardState::write`] wrote.
    pub fn read(path: &Path) -> Result<ShardState, FrameworkError> {
        let bytes = std::fs::read(path)
            .map_err(|e| FrameworkError::Io(format!("cannot read {}: {e}", path.display())))?;
        let (state, read) = bincode::serde::decode_from_slice(&bytes, bincode::config::standard())
            .map_err(|e| {
                FrameworkError::Io(format!("{} is not a shard's state: {e}", path.display()))
            })?;
        if read != bytes.len() {
            return Err(FrameworkError::Io(format!(
                "{} is not a shard's state: trailing bytes",
                path.display()
            )));
        }
        Ok(state)
    }
}
