//! Time per event of hh4b-jets' clustering on the particles of a Parquet file (made by
//! `hh4b generate`), for the comparison with FastJet in `jets/scripts/bench_vs_fastjet.sh`.
//!
//!     cargo run --release -p hh4b-jets --example cluster_bench -- FILE [ROUNDS]
//!
//! Prints, per collection, the best of ROUNDS passes over all events, in µs of this thread's
//! CPU time per event (on a shared machine, time spent descheduled would swamp wall-clock
//! numbers): AK4 (anti-kt 0.4, pT > 15), AK8 (anti-kt 0.8, pT > 150), and AK8 with trimming.

use hh4b_jets::{Algorithm, ClusterSequence, JetDefinition, PseudoJet, Trimming};

#[path = "../tests/common/particles.rs"]
mod particles;
use particles::read_particles;

/// `struct timespec` of Linux on 64-bit targets.
#[repr(C)]
struct Timespec {
    sec: i64,
    nsec: i64,
}

unsafe extern "C" {
    /// libc's clock_gettime (always linked on Linux); std has no thread CPU clock.
    fn clock_gettime(clock: i32, ts: *mut Timespec) -> i32;
}

/// This thread's CPU time in seconds (CLOCK_THREAD_CPUTIME_ID = 3 on Linux).
fn thread_cpu_seconds() -> f64 {
    let mut ts = Timespec { sec: 0, nsec: 0 };
    // SAFETY: ts is a valid, writable timespec; the call only writes it.
    let rc = unsafe { clock_gettime(3, &mut ts) };
    assert_eq!(rc, 0, "clock_gettime(CLOCK_THREAD_CPUTIME_ID) failed");
    ts.sec as f64 + ts.nsec as f64 * 1e-9
}

/// Best-of-`rounds` µs per event of `work` over all events; also returns a checksum (number of
/// jets) so the work cannot be optimised away.
fn time(
    events: &[Vec<PseudoJet>],
    rounds: usize,
    work: impl Fn(&[PseudoJet]) -> usize,
) -> (f64, usize) {
    let mut best = f64::INFINITY;
    let mut count = 0;
    for _ in 0..rounds {
        let start = thread_cpu_seconds();
        count = events.iter().map(|e| work(e)).sum();
        best = best.min(thread_cpu_seconds() - start);
    }
    (best / events.len() as f64 * 1e6, count)
}

/// Clusters one event and counts its jets above pt_min.
fn cluster(event: &[PseudoJet], def: &JetDefinition, pt_min: f64) -> usize {
    ClusterSequence::new(event, def)
        .unwrap()
        .inclusive_jets(pt_min)
        .len()
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let path = args.get(1).expect("usage: cluster_bench FILE [ROUNDS]");
    let rounds = args
        .get(2)
        .map_or(5, |r| r.parse().expect("ROUNDS is a number"));
    let events = read_particles(path);
    let ak4 = JetDefinition::new(Algorithm::AntiKt, 0.4).unwrap();
    let ak8 = JetDefinition::new(Algorithm::AntiKt, 0.8).unwrap();
    let (t4, n4) = time(&events, rounds, |e| cluster(e, &ak4, 15.0));
    let (t8, n8) = time(&events, rounds, |e| cluster(e, &ak8, 150.0));
    let (t8t, _) = time(&events, rounds, |e| {
        let seq = ClusterSequence::new(e, &ak8).unwrap();
        let jets = seq.inclusive_jets(150.0);
        for &j in &jets {
            let parts: Vec<PseudoJet> = seq.constituents(j).iter().map(|&i| e[i]).collect();
            std::hint::black_box(Trimming::CMS.trim(seq.jet(j), &parts).unwrap());
        }
        jets.len()
    });
    println!(
        "rust ak4: {t4:.1} us/event ({} events, {n4} jets)",
        events.len()
    );
    println!("rust ak8: {t8:.1} us/event ({n8} jets)");
    println!("rust ak8+trim: {t8t:.1} us/event");
}
