//! A job config (TOML text) through the loader and the job builder: any text gives a job or
//! a list of errors, never a panic.
#![no_main]

use hh4b_framework::{Config, Job};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|text: &str| {
    let Ok(config) = Config::from_toml_str(text) else {
        return;
    };
    // Building checks every module's parameters and the wiring; nothing is written (the
    // output directory is made only when the job runs).
    let registry = hh4b_modules::registry();
    let _ = Job::build(
        config,
        &registry,
        std::env::temp_dir().join("hh4b-fuzz-out"),
    );
});
