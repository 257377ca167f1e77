//! The sources read files by path: each fuzz input is written to one scratch file per process
//! and read to the end by the source under test.

use hh4b_framework::harness::configure;
use hh4b_framework::{Configurable, Source};
use std::path::PathBuf;

/// Writes `bytes` to this process's scratch file with extension `ext` and returns its path.
fn write(bytes: &[u8], ext: &str) -> PathBuf {
    let path = std::env::temp_dir().join(format!("hh4b-fuzz-{}.{ext}", std::process::id()));
    std::fs::write(&path, bytes).expect("scratch file for the fuzz input");
    path
}

/// Reads `bytes`, as a file with extension `ext`, with source `S` (`files = [that file]`)
/// until the end or the first error: anything but a panic is a pass.
pub fn read_to_end<S: Configurable + Source>(bytes: &[u8], ext: &str) {
    let path = write(bytes, ext);
    let params = format!("files = [{:?}]", path.display().to_string());
    let Ok(mut source) = configure::<S>(&params) else {
        return;
    };
    while let Ok(Some(pending)) = source.next_batch(16) {
        if pending.materialize().is_err() {
            break;
        }
    }
}
