//! Throughput of the toy generator on one thread, per process.
//!
//! Run with `cargo run --release -p hh4b-toygen --example toygen_bench [events] [process]`.
//! Each process runs three times and the best run is kept (the usual defence against a noisy,
//! shared machine). Besides the wall-clock rate it prints the rate per CPU-second of this
//! thread (from Linux's /proc/self/schedstat), which excludes time the thread waited for a core.

use std::time::Instant;

use arrow_array::Array;
use hh4b_toygen::{Generator, Process};

/// CPU time this process's main thread has run, in seconds (Linux only).
fn cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/schedstat").ok()?;
    let ns: f64 = stat.split_whitespace().next()?.parse().ok()?;
    Some(ns * 1e-9)
}

/// One timed run: (wall seconds, CPU seconds if known, particles generated), or the error.
fn run(
    generator: &Generator,
    events: usize,
    batch_size: usize,
) -> Result<(f64, Option<f64>, usize), String> {
    let (wall, cpu) = (Instant::now(), cpu_seconds());
    let mut particles = 0usize;
    let mut first = 0usize;
    while first < events {
        let n = batch_size.min(events - first);
        let batch = generator
            .generate_batch(first as u64, n)
            .map_err(|e| e.to_string())?;
        if let Some(col) = batch.column_by_name("part_px") {
            particles += col.to_data().child_data()[0].len();
        }
        first += n;
    }
    let cpu = cpu.zip(cpu_seconds()).map(|(a, b)| b - a);
    Ok((wall.elapsed().as_secs_f64(), cpu, particles))
}

fn main() {
    let mut args = std::env::args().skip(1);
    let events: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(20_000);
    let only: Option<Process> = args.next().and_then(|a| a.parse().ok());
    let batch_size = 1000;
    println!(
        "{:<7} {:>8} {:>12} {:>14} {:>13}",
        "process", "events", "events/s", "events/cpu-s", "particles/ev"
    );
    for process in Process::all()
        .into_iter()
        .filter(|p| only.is_none_or(|o| o == *p))
    {
        let generator = Generator::new(process, 2026);
        let mut best: Option<(f64, Option<f64>, usize)> = None;
        for _ in 0..3 {
            match run(&generator, events, batch_size) {
                Ok(r) => {
                    if best.is_none_or(|b| r.0 < b.0) {
                        best = Some(r);
                    }
                }
                Err(e) => {
                    eprintln!("{process}: {e}");
                    return;
                }
            }
        }
        let Some((wall, cpu, particles)) = best else {
            return;
        };
        let per_cpu = cpu.map_or("n/a".to_string(), |c| format!("{:.0}", events as f64 / c));
        println!(
            "{:<7} {:>8} {:>12.0} {:>14} {:>13.1}",
            process.name(),
            events,
            events as f64 / wall,
            per_cpu,
            particles as f64 / events as f64
        );
    }
}
