//! A whole file (mutated from real ROOT files) opened and read to the end by `RootTree`.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|bytes: &[u8]| {
    // One scratch file per process: the reader takes paths.
    let path = std::env::temp_dir().join(format!("hh4b-rootio-fuzz-{}.root", std::process::id()));
    std::fs::write(&path, bytes).expect("scratch file for the fuzz input");
    hh4b_rootio::fuzzing::read_file(&path, &["Delphes", "tree"]);
});
