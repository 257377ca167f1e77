//! `hh4b model-bench`: times an ONNX model on synthetic inputs through the modules' loader and
//! runner, and prints `ms_per_item = <value>` (the benchmark scripts read that line).

use anyhow::{Context, Result};
use clap::Args;
use hh4b_onnx::OnnxModel;
use hh4b_onnx::bench::{BenchSpec, bench, profile, profile_nodes};
use std::path::PathBuf;

/// `hh4b model-bench`.
#[derive(Args)]
pub struct ModelBenchArgs {
    /// The ONNX model (weaver layout: inputs `[N, C, P]`).
    model: PathBuf,
    /// Particles per item.
    #[arg(long, default_value_t = 128)]
    n_pf: usize,
    /// Items per model call.
    #[arg(long, default_value_t = 1)]
    batch: usize,
    /// Threads; each runs one batch per iteration.
    #[arg(long, default_value_t = 1)]
    threads: usize,
    /// Timed iterations (after one warm-up).
    #[arg(long, default_value_t = 5)]
    iters: usize,
    /// Also print the time per operator type and the slowest nodes of one batch.
    #[arg(long)]
    profile: bool,
}

/// Loads the model, times it and prints the result.
pub fn execute(args: ModelBenchArgs) -> Result<()> {
    let start = std::time::Instant::now();
    let model = OnnxModel::load(&args.model).context("model-bench")?;
    let load = start.elapsed().as_secs_f64();
    let spec = BenchSpec {
        n_pf: args.n_pf,
        batch: args.batch,
        threads: args.threads,
        iters: args.iters,
    };
    if args.profile {
        let ops = profile(&model, spec)?;
        let total: f64 = ops.iter().map(|(_, s)| s).sum();
        println!("{:<24} {:>10} {:>7}", "op", "ms", "share");
        for (op, s) in ops.iter().take(20) {
            println!("{op:<24} {:>10.2} {:>6.1}%", 1e3 * s, 100.0 * s / total);
        }
        println!("\n{:<72} {:<16} {:>10}", "node", "op", "ms");
        for node in profile_nodes(&model, spec)?.iter().take(25) {
            println!(
                "{:<72} {:<16} {:>10.2}",
                node.name,
                node.op,
                1e3 * node.seconds
            );
        }
        println!();
    }
    let r = bench(&model, spec)?;
    println!(
        "model = {}\nload_s = {load:.2}\nn_pf = {}\nbatch = {}\nthreads = {}\nitems = {}\nseconds = {:.3}",
        args.model.display(),
        spec.n_pf,
        spec.batch,
        spec.threads,
        r.items,
        r.seconds
    );
    println!("ms_per_item = {:.3}", r.ms_per_item);
    Ok(())
}
