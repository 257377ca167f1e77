//! A Parquet file (mutated from the committed fixtures) read to the end by `ParquetSource`.
#![no_main]

use hh4b_modules::io::ParquetSource;
use libfuzzer_sys::fuzz_target;

mod input_file;

fuzz_target!(|bytes: &[u8]| input_file::read_to_end::<ParquetSource>(bytes, "parquet"));
