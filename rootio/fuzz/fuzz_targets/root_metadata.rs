//! The `TTree` and streamer-info parsers on uncompressed payloads (a key length, then the
//! payload), mutated from real files' metadata (`cargo run --bin seeds`).
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|input: &[u8]| hh4b_rootio::fuzzing::parse_metadata(input));
