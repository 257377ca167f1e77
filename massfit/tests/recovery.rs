//! Recovery of known DCB peaks from synthetic grids, the exchange logic, and degenerate inputs.

use hh4b_massfit::{
    Background, FitConfig, FitStatus, GRID_SIZE, Grid, N_CELLS, Peak, Tails, cell_centre, fit,
    fit_scores,
};
use rand::rngs::SmallRng;
use rand::{RngExt, SeedableRng};

const TAILS: Tails = Tails {
    alpha_lo: 1.5,
    n_lo: 3.0,
    alpha_hi: 1.5,
    n_hi: 3.0,
};

fn peak(amplitude: f64, m1: f64, m2: f64, sigma1: f64, sigma2: f64, theta: f64) -> Peak {
    Peak {
        amplitude,
        m1,
        m2,
        sigma1,
        sigma2,
        theta,
        tails: TAILS,
    }
}

/// A grid from `peaks` over a flat background, plus Gaussian noise of `noise` × the largest
/// cell (negative cells clipped to zero, as the classifier's scores are).
fn synthetic(peaks: &[Peak], noise: f64, seed: u64) -> Grid {
    let bg = Background {
        amplitude: 0.002,
        x_c: 120.0,
        y_c: 120.0,
        s_x: 0.0,
        s_y: 0.0,
        l_x: 0.0,
        l_y: 0.0,
    };
    let mut cells = [0.0; N_CELLS];
    for (c, v) in cells.iter_mut().enumerate() {
        let (x, y) = (cell_centre(c / GRID_SIZE), cell_centre(c % GRID_SIZE));
        *v = bg.symmetric_value(x, y) + peaks.iter().map(|p| p.pair_value(x, y)).sum::<f64>();
    }
    let max = cells.iter().fold(0.0f64, |a, &b| a.max(b));
    let mut rng = SmallRng::seed_from_u64(seed);
    for v in cells.iter_mut() {
        // Box–Muller: one standard normal from two uniforms.
        let (u1, u2): (f64, f64) = (rng.random(), rng.random());
        let z = (-2.0 * (1.0 - u1).ln()).sqrt() * (std::f64::consts::TAU * u2).cos();
        *v = (*v + noise * max * z).max(0.0);
    }
    Grid::from_cells(&cells).expect("synthetic grids are valid")
}

fn assert_recovered(grid: &Grid, truth: (f64, f64), tol: f64) {
    let res = fit(grid, &FitConfig::default());
    assert!(!res.status.is_fallback(), "{res:?}");
    let (m1, m2) = (truth.0.min(truth.1), truth.0.max(truth.1));
    assert!(
        (res.m1 - m1).abs() < tol && (res.m2 - m2).abs() < tol,
        "truth ({m1}, {m2}), got ({}, {}) status {:?}",
        res.m1,
        res.m2,
        res.status
    );
}

#[test]
fn single_peaks_are_recovered() {
    for (seed, (m1, m2, s1, s2, th)) in [
        (110.0, 150.0, 10.0, 12.0, 0.0),
        (86.0, 128.0, 8.0, 15.0, 0.3),
        (142.0, 97.0, 12.0, 9.0, -0.2),
        (71.0, 176.0, 9.0, 9.0, 0.1),
    ]
    .into_iter()
    .enumerate()
    {
        let grid = synthetic(&[peak(0.05, m1, m2, s1, s2, th)], 0.01, seed as u64);
        assert_recovered(&grid, (m1, m2), 2.0);
    }
}

#[test]
fn peaks_near_the_diagonal() {
    let grid = synthetic(&[peak(0.05, 115.0, 140.0, 9.0, 9.0, 0.0)], 0.01, 11);
    assert_recovered(&grid, (115.0, 140.0), 2.0);
    let grid = synthetic(&[peak(0.05, 125.0, 125.0, 12.0, 12.0, 0.0)], 0.01, 12);
    assert_recovered(&grid, (125.0, 125.0), 2.0);
    // A peak closer to its mirror than ~2σ merges with it (the paper's residual diagonal
    // accumulation, which the correction removes): the mean mass is still right.
    let grid = synthetic(&[peak(0.05, 121.0, 134.0, 9.0, 9.0, 0.0)], 0.01, 13);
    let res = fit(&grid, &FitConfig::default());
    assert!(!res.status.is_fallback());
    assert!((0.5 * (res.m1 + res.m2) - 127.5).abs() < 2.0, "{res:?}");
    assert!(res.m2 - res.m1 < 13.0 + 2.0, "{res:?}");
}

#[test]
fn peaks_at_the_edges_are_recovered() {
    let grid = synthetic(&[peak(0.05, 52.0, 188.0, 8.0, 8.0, 0.0)], 0.01, 21);
    assert_recovered(&grid, (52.0, 188.0), 2.0);
    let grid = synthetic(&[peak(0.05, 48.0, 85.0, 8.0, 10.0, 0.0)], 0.01, 22);
    assert_recovered(&grid, (48.0, 85.0), 2.0);
    let grid = synthetic(&[peak(0.05, 155.0, 193.0, 10.0, 8.0, 0.0)], 0.01, 23);
    assert_recovered(&grid, (155.0, 193.0), 2.0);
}

#[test]
fn double_peak_primary_and_secondary() {
    let strong = peak(0.06, 95.0, 160.0, 9.0, 9.0, 0.0);
    let weak = peak(0.025, 125.0, 128.0, 9.0, 9.0, 0.0);
    let grid = synthetic(&[strong, weak], 0.005, 31);
    assert_recovered(&grid, (95.0, 160.0), 2.0);
    let always = FitConfig {
        secondary_always: true,
        ..FitConfig::default()
    };
    let res = fit(&grid, &always);
    let sec = res
        .secondary
        .expect("the weaker peak is found in the residual");
    // By default stage two runs only when an exchange could need it: same estimate.
    let lazy = fit(&grid, &FitConfig::default());
    assert!(lazy.secondary.is_none() && !lazy.exchanged);
    assert_eq!((lazy.m1, lazy.m2, lazy.chi2), (res.m1, res.m2, res.chi2));
    let (s1, s2) = sec.folded_centre();
    assert!(
        (s1 - 125.0).abs() < 4.0 && (s2 - 128.0).abs() < 4.0,
        "{sec:?}"
    );
}

#[test]
fn primary_outside_the_window_is_exchanged() {
    // A strong peak centred below 40 GeV (only its tail is on the grid) and a weaker one
    // inside: the fit first takes the edge peak, then promotes the inner one.
    let outside = peak(1.5, 28.0, 140.0, 8.0, 10.0, 0.0);
    let inside = peak(0.05, 118.0, 132.0, 9.0, 9.0, 0.0);
    let grid = synthetic(&[outside, inside], 0.002, 41);
    let res = fit(&grid, &FitConfig::default());
    assert!(res.exchanged, "{res:?}");
    assert!(res.primary.is_some_and(|p| p.inside_window()));
    assert!(
        (res.m1 - 118.0).abs() < 3.0 && (res.m2 - 132.0).abs() < 3.0,
        "{res:?}"
    );
}

#[test]
fn degenerate_inputs_return_a_status() {
    let cfg = FitConfig::default();
    let finite = |r: &hh4b_massfit::MassFit| r.m1.is_finite() && r.m2.is_finite() && r.m1 <= r.m2;

    let zeros = fit_scores(&[0.0; 136], &cfg);
    assert_eq!(zeros.status, FitStatus::EmptyGrid);
    assert!(finite(&zeros));

    let uniform = fit_scores(&[1.0 / 136.0; 138], &cfg);
    assert!(finite(&uniform) && uniform.chi2.is_finite(), "{uniform:?}");

    let mut hot = [0.0f32; 136];
    hot[40] = 1.0;
    let one = fit_scores(&hot, &cfg);
    assert!(finite(&one), "{one:?}");

    for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY, -1.0] {
        let mut s = [0.01f32; 136];
        s[5] = bad;
        s[77] = 0.5;
        let r = fit_scores(&s, &cfg);
        assert_eq!(r.status, FitStatus::InvalidScores);
        assert!(finite(&r));
        assert_eq!(
            (r.m1, r.m2),
            Grid::from_scores(&[&s[..5], &[0.0], &s[6..]].concat())
                .expect("valid once the bad score is zeroed")
                .max_bin()
        );
    }
    assert_eq!(fit_scores(&[0.3; 7], &cfg).status, FitStatus::InvalidScores);
    assert_eq!(fit_scores(&[], &cfg).status, FitStatus::InvalidScores);
    let huge = fit_scores(&[f32::MAX; 136], &cfg);
    assert!(finite(&huge));
}

#[test]
fn smooth_grids_converge_within_the_budget() {
    // Peaks anywhere in the window, round or elongated, rotated, with random tails, on the
    // flat background and without noise: the fit should end on a stopping rule, not the cap.
    let mut rng = SmallRng::seed_from_u64(2508_15048);
    let n = 200;
    let (mut capped, mut errors) = (0, Vec::with_capacity(n));
    for seed in 0..n {
        let (a, b) = (rng.random_range(40.0..200.0), rng.random_range(40.0..200.0));
        let truth = Peak {
            tails: Tails {
                alpha_lo: rng.random_range(1.0..2.5),
                n_lo: rng.random_range(2.0..8.0),
                alpha_hi: rng.random_range(1.0..2.5),
                n_hi: rng.random_range(2.0..8.0),
            },
            ..peak(
                0.05,
                a,
                b,
                rng.random_range(4.0..30.0),
                rng.random_range(4.0..30.0),
                rng.random_range(-0.4..0.4),
            )
        };
        let res = fit(
            &synthetic(&[truth], 0.0, seed as u64),
            &FitConfig::default(),
        );
        assert!(!res.status.is_fallback(), "{truth:?}: {res:?}");
        capped += usize::from(res.status == FitStatus::MaxIterations);
        errors.push((res.m1 - a.min(b)).abs().max((res.m2 - a.max(b)).abs()));
    }
    errors.sort_by(f64::total_cmp);
    println!(
        "{capped}/{n} at the iteration cap; |Δm| median {:.3}, 95% {:.3} GeV",
        errors[n / 2],
        errors[n * 95 / 100]
    );
    assert!(
        capped * 100 <= n,
        "{capped} of {n} fits reached the iteration cap"
    );
    assert!(
        errors[n / 2] < 0.05 && errors[n * 95 / 100] < 0.5,
        "{errors:?}"
    );
}
