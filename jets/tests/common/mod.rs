//! Helpers shared by the tests (and the benchmark example).

pub mod particles;
