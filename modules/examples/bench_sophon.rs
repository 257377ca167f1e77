//! Benchmark of the SophonAK4 tagger: jets/s through the `SophonAK4` producer on a jets file
//! written by `scripts/sophon_reference.py --jets-only`, on a rayon pool of `--threads`.
//!
//! `cargo run --release -p hh4b-modules --example bench_sophon -- --jets J.json --threads 2`
//! prints `jets_per_s = <value>`; `scripts/bench_sophon.sh` compares it with onnxruntime.
//! `--profile 1` prints instead the time per tract operator type over one pass (one thread).

// The reference fields (features, probs) are read by the parity tests, not here.
#[allow(dead_code)]
#[path = "../tests/common/sophon_jets.rs"]
mod sophon_jets;

use hh4b_framework::harness::{configure, produce};
use hh4b_modules::btag::SophonAK4;
use hh4b_modules::btag::features::{ConstituentOrder, JetAxis, jet_inputs, ordered_constituents};
use hh4b_onnx::{Batching, OnnxModel, SequenceItem, profile_items};
use std::path::PathBuf;
use std::time::Instant;

fn main() {
    let mut jets = PathBuf::from("/tmp/sophon_bench_jets.json");
    let mut model = PathBuf::from("../shared/models/sophonak4.onnx");
    let (mut threads, mut batch, mut repeat, mut profile) = (1usize, 16usize, 3usize, 0usize);
    let args: Vec<String> = std::env::args().skip(1).collect();
    for pair in args.chunks(2) {
        let value = pair.get(1).cloned().unwrap_or_default();
        let number = || {
            value
                .parse::<usize>()
                .unwrap_or_else(|_| panic!("{}: not a number: {value}", pair[0]))
        };
        match pair[0].as_str() {
            "--jets" => jets = PathBuf::from(&value),
            "--model" => model = PathBuf::from(&value),
            "--threads" => threads = number(),
            "--batch" => batch = number(),
            "--repeat" => repeat = number(),
            "--profile" => profile = number(),
            other => panic!("unknown argument {other}"),
        }
    }
    let reference = sophon_jets::read_jets(&jets);
    if profile > 0 {
        print_profile(&reference, &model, batch);
        return;
    }
    let events = sophon_jets::events(&reference, 4);
    let params = format!(
        "jets = 'ak4'\nmodel = '{}'\nitems_per_call = {batch}",
        model.display()
    );
    let t0 = Instant::now();
    let tagger: SophonAK4 = configure(&params).unwrap_or_else(|e| panic!("{e:?}"));
    eprintln!(
        "model loaded and optimised in {:.2} s",
        t0.elapsed().as_secs_f64()
    );
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("rayon pool");
    pool.install(|| {
        produce(&tagger, "btag", &events).expect("warm-up run");
        let t = Instant::now();
        for _ in 0..repeat {
            produce(&tagger, "btag", &events).expect("timed run");
        }
        let s = t.elapsed().as_secs_f64();
        let n = (reference.len() * repeat) as f64;
        println!(
            "threads = {threads} batch = {batch} jets = {}",
            reference.len()
        );
        println!("ms_per_jet = {:.4}", 1e3 * s / n);
        println!("jets_per_s = {:.1}", n / s);
    });
}

/// Time per tract operator type over one pass of all jets, batched as the tagger does.
fn print_profile(jets: &[sophon_jets::ReferenceJet], model: &std::path::Path, batch: usize) {
    let onnx = OnnxModel::shared(model).unwrap_or_else(|e| panic!("{e}"));
    let items: Vec<SequenceItem> = jets
        .iter()
        .filter_map(|j| {
            let parts = j.particles();
            let all: Vec<usize> = (0..parts.len()).collect();
            let order = ordered_constituents(&parts, &all, 128, ConstituentOrder::Pt);
            let axis = JetAxis {
                pt: j.jet.pt,
                eta: j.jet.eta,
                phi: j.jet.phi,
                energy: j.jet.energy,
            };
            jet_inputs(&parts, &axis, &order)
        })
        .collect();
    let batching = Batching { max_batch: batch };
    let ops = profile_items(&onnx, &items, batching).unwrap_or_else(|e| panic!("{e}"));
    let total: f64 = ops.iter().map(|o| o.1).sum();
    println!(
        "{} jets, batch {batch}: {:.3} s in tract operators",
        items.len(),
        total
    );
    for (op, secs) in ops.iter().take(15) {
        println!(
            "{:>8.1} ms {:>5.1}%  {op}",
            1e3 * secs,
            100.0 * secs / total
        );
    }
}
