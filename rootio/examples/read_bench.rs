//! Reading speed of branches of a ROOT file, as `RootSource` reads them: batches of entries,
//! each decoded by whichever of `threads` workers takes it (benches/root_vs_uproot.sh).
//!
//!     cargo run --release -p hh4b-rootio --example read_bench -- FILE THREADS BATCH BRANCH...

use hh4b_rootio::RootTree;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

/// The next batch, ending where `RootSource` would end it (a cluster boundary in reach).
fn claim(tree: &RootTree, columns: &[usize], next: &AtomicU64, batch: u64) -> (u64, u64) {
    let mut first = next.load(Ordering::Relaxed);
    loop {
        let end = tree.batch_end(columns, first, batch);
        match next.compare_exchange(first, end.max(first), Ordering::Relaxed, Ordering::Relaxed) {
            Ok(_) => return (first, end),
            Err(now) => first = now,
        }
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [file, threads, batch, branches @ ..] = args.as_slice() else {
        return Err("usage: read_bench FILE THREADS BATCH BRANCH...".into());
    };
    let (threads, batch): (usize, u64) = (threads.parse()?, batch.parse()?);
    let start = Instant::now();
    let tree = RootTree::open(file, "tree")?;
    let columns = branches
        .iter()
        .map(|b| {
            tree.branch_index(b)
                .ok_or_else(|| tree.no_branch(b, String::new()))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let (next, read) = (AtomicU64::new(0), AtomicU64::new(0));
    std::thread::scope(|s| {
        for _ in 0..threads {
            s.spawn(|| -> Result<(), hh4b_rootio::RootError> {
                loop {
                    let (first, end) = claim(&tree, &columns, &next, batch);
                    if first >= tree.entries() {
                        return Ok(());
                    }
                    let rows = (end - first) as usize;
                    let b = tree.read(&columns, first, rows)?;
                    read.fetch_add(b.num_rows() as u64, Ordering::Relaxed);
                }
            });
        }
    });
    let (n, dt) = (read.load(Ordering::Relaxed), start.elapsed().as_secs_f64());
    println!(
        "hh4b-rootio, {threads} thread(s): {n} events, {:.0} events/s ({dt:.2} s)",
        n as f64 / dt
    );
    Ok(())
}
