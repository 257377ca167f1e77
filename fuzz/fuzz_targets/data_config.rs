//! A weaver data config (YAML text) through the reader, then every input group, label and the
//! selection evaluated on a small fixed batch: errors, never a panic.
#![no_main]

use batch::{ROWS, lookup};
use hh4b_weaver::{BatchInputs, DataConfig, Evaluator, Labels, Length};
use libfuzzer_sys::fuzz_target;

mod batch;

fuzz_target!(|text: &str| {
    let Ok(config) = DataConfig::from_yaml_str(text) else {
        return;
    };
    let mut evaluator = Evaluator::new(&config, ROWS, lookup);
    let groups = config.inputs.iter().collect();
    if let Ok(inputs) = BatchInputs::evaluate(&mut evaluator, groups) {
        for row in 0..ROWS {
            let _ = inputs.event(row, Length::Real);
            let _ = inputs.event(row, Length::Fixed);
        }
    }
    let mut names: Vec<&str> = config
        .new_variables
        .iter()
        .map(|(n, _)| n.as_str())
        .collect();
    if let Labels::Custom(labels) = &config.labels {
        names.extend(labels.iter().map(|(n, _)| n.as_str()));
    }
    for name in names {
        let _ = evaluator.variable(name);
    }
});
