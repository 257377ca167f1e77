//! Helpers shared by the integration tests of the ONNX runner and of the SophonAK4 module
//! (`modules/tests/sophon_parity.rs` includes this file by path).

use std::path::PathBuf;

/// A model in `../shared/models` beside the workspace; panics with a clear message if absent.
pub fn shared_model(name: &str) -> PathBuf {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../shared/models")
        .join(name);
    assert!(
        path.exists(),
        "model {} is missing: these tests need ../shared/models beside the workspace",
        path.display()
    );
    path
}
