//! The commit `hh4b` is built from, for shard manifests (`HH4B_COMMIT`): `git rev-parse`, or
//! "unknown" outside a git checkout. Uncommitted changes are not part of it.
use std::process::Command;

fn main() {
    for watched in [".git/HEAD", ".git/refs/heads", ".git/packed-refs"] {
        println!("cargo:rerun-if-changed={watched}");
    }
    let commit = Command::new("git")
        .args(["rev-parse", "--short=12", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .filter(|c| !c.is_empty())
        .unwrap_or_else(|| "unknown".to_string());
    println!("cargo:rustc-env=HH4B_COMMIT={commit}");
}
