//! The diagonal correction on QCD-like inputs: per-event estimates pile up on the diagonal
//! (a peak closer to its mirror than its width merges with it, as in the fit) while the
//! summed p(m_h1, m_h2) is smooth.

use hh4b_massfit::{
    Correction, CorrectionBinning, CorrectionBuilder, CorrectionError, GRID_SIZE, Grid, N_CELLS,
    Peak, Tails, cell_centre, cell_index,
};
use rand::rngs::SmallRng;
use rand::{RngExt, SeedableRng};

struct Event {
    d: f64,
    m1: f64,
    m2: f64,
    grid: Grid,
}

/// Broad, nearly Gaussian blobs at (a, b) and its mirror over a flat floor, smooth when
/// summed over events. The estimate is the blob's centre, or, when the blob is closer to
/// its mirror than its width, the point on the diagonal with the same mean mass.
fn qcd_like(n: usize, seed: u64) -> Vec<Event> {
    let mut rng = SmallRng::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            let sigma = 12.0 + 14.0 * rng.random::<f64>();
            let blob = Peak {
                amplitude: 1.0,
                m1: 50.0 + 140.0 * rng.random::<f64>(),
                m2: 50.0 + 140.0 * rng.random::<f64>(),
                sigma1: sigma,
                sigma2: sigma,
                theta: 0.0,
                tails: Tails {
                    alpha_lo: 3.0,
                    n_lo: 10.0,
                    alpha_hi: 3.0,
                    n_hi: 10.0,
                },
            };
            let cells: [f64; N_CELLS] = std::array::from_fn(|c| {
                let (x, y) = (cell_centre(c / GRID_SIZE), cell_centre(c % GRID_SIZE));
                blob.pair_value(x, y) + 0.01
            });
            let grid = Grid::from_cells(&cells).expect("positive cells");
            let (lo, hi) = blob.folded_centre();
            let (m1, m2) = if hi - lo < sigma {
                (0.5 * (lo + hi), 0.5 * (lo + hi))
            } else {
                (lo, hi)
            };
            Event {
                d: rng.random(),
                m1,
                m2,
                grid,
            }
        })
        .collect()
}

/// Share of the points that fall in diagonal cells.
fn diagonal_share(points: impl Iterator<Item = (f64, f64)>) -> f64 {
    let (mut diag, mut all) = (0usize, 0usize);
    for (m1, m2) in points {
        all += 1;
        if cell_index(m1).is_some() && cell_index(m1) == cell_index(m2) {
            diag += 1;
        }
    }
    diag as f64 / all as f64
}

fn derive(events: &[Event]) -> Result<Correction, CorrectionError> {
    // Two per-thread-style accumulators, merged in order.
    let mut even = CorrectionBuilder::new(CorrectionBinning::default())?;
    let mut odd = even.clone();
    for (k, e) in events.iter().enumerate() {
        let b = if k % 2 == 0 { &mut even } else { &mut odd };
        b.fill(e.d, e.m1, e.m2, &e.grid, 1.0)?;
    }
    even.merge(&odd)?;
    Ok(even.build())
}

#[test]
fn correction_removes_the_diagonal_over_density() -> Result<(), CorrectionError> {
    let events = qcd_like(6000, 7);
    let mut summed = [0.0; N_CELLS];
    for e in &events {
        summed
            .iter_mut()
            .zip(e.grid.cells())
            .for_each(|(s, p)| *s += p);
    }
    let target: f64 = (0..GRID_SIZE)
        .map(|i| summed[i * GRID_SIZE + i])
        .sum::<f64>()
        / summed.iter().sum::<f64>();

    let correction = Correction::from_json(&derive(&events)?.to_json()?)?;
    let before = diagonal_share(events.iter().map(|e| (e.m1, e.m2)));
    let corrected: Vec<(f64, f64)> = events
        .iter()
        .map(|e| correction.apply(e.d, e.m1, e.m2))
        .collect();
    let after = diagonal_share(corrected.iter().copied());
    println!("diagonal share: summed p {target:.3}, before {before:.3}, after {after:.3}");

    assert!(before > 2.0 * target, "the inputs must show the pile-up");
    assert!(
        (after - target).abs() < 0.25 * target,
        "after {after:.3} vs target {target:.3}"
    );
    for (e, &(c1, c2)) in events.iter().zip(&corrected) {
        // Perpendicular to the diagonal: the mean mass is kept, the order too.
        assert!((0.5 * (c1 + c2) - 0.5 * (e.m1 + e.m2)).abs() < 1e-9);
        assert!(c1 <= c2 && c1.is_finite());
    }
    Ok(())
}

#[test]
fn derivation_is_deterministic_and_robust() -> Result<(), CorrectionError> {
    let events = qcd_like(300, 8);
    let a = derive(&events)?;
    assert_eq!(a, derive(&events)?);
    assert_eq!(a.apply(0.5, f64::NAN, 100.0).1, 100.0);
    let (m1, m2) = a.apply(2.0, 300.0, -50.0); // out of range in every axis: clamped bins
    assert!(m1.is_finite() && m2.is_finite());

    let mut b = CorrectionBuilder::new(CorrectionBinning::default())?;
    let grid = &events[0].grid;
    assert!(matches!(
        b.fill(f64::NAN, 100.0, 110.0, grid, 1.0),
        Err(CorrectionError::NonFinite)
    ));
    let other = CorrectionBuilder::new(CorrectionBinning {
        d_edges: vec![0.0, 1.0],
        ..CorrectionBinning::default()
    })?;
    assert!(matches!(
        b.merge(&other),
        Err(CorrectionError::BinningMismatch)
    ));
    // An empty builder corrects nothing.
    assert_eq!(b.build().apply(0.5, 100.0, 110.0), (100.0, 110.0));

    let json = a.to_json()?.replacen("0.0", "7.0", 1);
    assert!(Correction::from_json(&json).is_err());
    assert!(Correction::from_json("{}").is_err());
    Ok(())
}
