//! One `new_variables` expression through the parser and the evaluator on a small fixed batch.
#![no_main]

use batch::{ROWS, lookup};
use hh4b_weaver::expr::parse;
use hh4b_weaver::{DataConfig, Evaluator, Labels};
use libfuzzer_sys::fuzz_target;

mod batch;

fuzz_target!(|text: &str| {
    let Ok(expr) = parse(text) else {
        return;
    };
    let config = DataConfig {
        selection: None,
        new_variables: vec![("fuzzed".to_string(), expr)],
        inputs: Vec::new(),
        labels: Labels::None,
        observers: Vec::new(),
    };
    let _ = Evaluator::new(&config, ROWS, lookup).variable("fuzzed");
});
