//! A ROOT file (mutated from the committed fixtures) read to the end by `RootSource`.
#![no_main]

use hh4b_modules::io::RootSource;
use libfuzzer_sys::fuzz_target;

mod input_file;

fuzz_target!(|bytes: &[u8]| input_file::read_to_end::<RootSource>(bytes, "root"));
