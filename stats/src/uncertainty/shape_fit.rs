//! The study's shapes fitted to events (an ntuple's events passing a D threshold), before the
//! toys: an unbinned maximum-likelihood fit of each shape normalised over the fit region,
//! −ln L(θ) = −Σ_i w̃_i ln f_θ(x_i) + (Σ_i w̃_i) ln ∫_fit f_θ, over the events in the fit
//! region, w̃ the weights over their mean (one process has one weight, so this is the plain
//! unbinned likelihood and its errors are those of the events' count).
//!
//! - ZZ: the peak position and the two core widths; the tails stay as given (a few dozen ZZ
//!   events do not constrain them).
//! - QCD: B(x, y) + B(y, x) with x_c = y_c at the square's centre, where only s_x + s_y and
//!   l_x + l_y matter, so s = s_x = s_y and l = l_x = l_y are fitted.
//!
//! The integral is the toys' own grid ([`integrate`]), so the fitted shape is normalised as the
//! study uses it. Derivatives are central differences fed to the crate's damped Newton.

use super::shapes::{Region, ZzShape, integrate};
use crate::error::{Result, StatsError};
use crate::linalg::solve;
use crate::minimise::{Evaluation, minimise};
use hh4b_massfit::Background;

/// One event on the mass plane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MassPoint {
    /// m_h1, GeV.
    pub m1: f64,
    /// m_h2, GeV.
    pub m2: f64,
    /// Its weight (σ·BR·L/N_gen).
    pub weight: f64,
}

/// Fewest events in the fit region a shape is fitted to.
pub const MIN_EVENTS: usize = 10;

/// A fitted shape with the errors of its fitted parameters and what it was fitted to.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FittedShape<S, const D: usize> {
    /// The shape.
    pub shape: S,
    /// The fitted parameters, in the order of [`ZZ_PARAMETERS`] or [`QCD_PARAMETERS`].
    pub parameters: [f64; D],
    /// Their errors from the inverse Hessian of −ln L.
    pub errors: [f64; D],
    /// Events in the fit region.
    pub events: usize,
    /// Σw of the events in the whole square (the study's expected yield).
    pub yield_in_square: f64,
}

/// Names of the fitted ZZ parameters.
pub const ZZ_PARAMETERS: [&str; 3] = ["mass", "sigma_along", "sigma_across"];
/// Names of the fitted QCD parameters.
pub const QCD_PARAMETERS: [&str; 2] = ["s_x = s_y", "l_x = l_y"];

/// Fits the ZZ shape's peak and core widths to `points`, starting from (and keeping the tails
/// of) `start`; `what` names the events in errors. The peak must stay inside the square and
/// both widths above 0.5 GeV.
pub fn fit_zz_shape(
    points: &[MassPoint],
    region: &Region,
    start: &ZzShape,
    what: &str,
) -> Result<FittedShape<ZzShape, 3>> {
    let shape = |p: &[f64; 3]| {
        let in_domain = p[0] > region.min && p[0] < region.max && p[1] > 0.5 && p[2] > 0.5;
        in_domain.then(|| ZzShape {
            mass: p[0],
            sigma_along: p[1],
            sigma_across: p[2],
            ..*start
        })
    };
    let start = [start.mass, start.sigma_along, start.sigma_across];
    let model = Model {
        names: &ZZ_PARAMETERS,
        domain: "the peak inside the square, both widths above 0.5 GeV, the shape positive \
                 over the whole square",
        shape,
        density: ZzShape::density,
    };
    fit(points, region, start, model, what)
}

/// Fits the symmetrised smooth QCD shape to `points`; `what` names the events in errors.
pub fn fit_qcd_shape(
    points: &[MassPoint],
    region: &Region,
    what: &str,
) -> Result<FittedShape<Background, 2>> {
    let centre = 0.5 * (region.min + region.max);
    let shape = |p: &[f64; 2]| {
        Some(Background {
            amplitude: 1.0,
            x_c: centre,
            y_c: centre,
            s_x: p[0],
            s_y: p[0],
            l_x: p[1],
            l_y: p[1],
        })
    };
    let model = Model {
        names: &QCD_PARAMETERS,
        domain: "the shape positive over the whole square",
        shape,
        density: Background::symmetric_value,
    };
    fit(points, region, [0.0, 0.0], model, what)
}

fn yield_in_square(points: &[MassPoint], region: &Region) -> f64 {
    points
        .iter()
        .filter(|p| region.in_square(p.m1, p.m2))
        .map(|p| p.weight)
        .sum()
}

/// A shape family with D parameters, as [`fit`] takes it.
struct Model<F, G, const D: usize> {
    /// The parameters' names, for messages.
    names: &'static [&'static str; D],
    /// Its domain in words, for messages.
    domain: &'static str,
    /// The shape at θ, or `None` outside its domain.
    shape: F,
    /// Its value at a point.
    density: G,
}

/// `name = value` of each parameter, for messages.
fn named<const D: usize>(names: &[&str; D], theta: &[f64; D]) -> String {
    let pairs: Vec<String> = names
        .iter()
        .zip(theta)
        .map(|(n, v)| format!("{n} = {v}"))
        .collect();
    pairs.join(", ")
}

/// The fit itself, from `start`; a shape that is not positive over the whole square is
/// outside the model's domain too.
fn fit<S, F, G, const D: usize>(
    points: &[MassPoint],
    region: &Region,
    start: [f64; D],
    model: Model<F, G, D>,
    what: &str,
) -> Result<FittedShape<S, D>>
where
    F: Fn(&[f64; D]) -> Option<S>,
    G: Fn(&S, f64, f64) -> f64,
{
    let Model {
        names,
        domain,
        shape,
        density,
    } = model;
    let problem = |message: String| StatsError::Study {
        origin: what.to_string(),
        message,
    };
    if let Some(p) = points
        .iter()
        .find(|p| !(p.m1.is_finite() && p.m2.is_finite() && p.weight.is_finite()))
    {
        return Err(problem(format!(
            "an event has m1 = {}, m2 = {}, weight = {}: not finite",
            p.m1, p.m2, p.weight
        )));
    }
    let fitted: Vec<&MassPoint> = points
        .iter()
        .filter(|p| region.in_fit(p.m1, p.m2))
        .collect();
    if fitted.len() < MIN_EVENTS {
        return Err(problem(format!(
            "{} events in the fit region: too few to fit the shape (at least {MIN_EVENTS})",
            fitted.len()
        )));
    }
    let mean_weight = fitted.iter().map(|p| p.weight).sum::<f64>() / fitted.len() as f64;
    if !(mean_weight > 0.0) || fitted.iter().any(|p| p.weight < 0.0) {
        return Err(problem(
            "the weights must be ≥ 0 with a positive sum".into(),
        ));
    }
    let nll = |theta: &[f64; D]| -> Option<f64> {
        let s = shape(theta)?;
        let f = |x: f64, y: f64| density(&s, x, y);
        // One pass over the grid gives the norm and whether the shape stays positive over
        // the whole square, as the study requires of it.
        let grid = integrate(&f, region, &[]);
        let norm = grid.fit;
        if !(norm > 0.0 && norm.is_finite() && grid.min_in_square.0 > 0.0) {
            return None;
        }
        let mut total = 0.0;
        let mut value = 0.0;
        for p in &fitted {
            let w = p.weight / mean_weight;
            let d = f(p.m1, p.m2);
            if !(d > 0.0) {
                return None;
            }
            value -= w * d.ln();
            total += w;
        }
        Some(value + total * norm.ln())
    };
    let steps: [f64; D] = std::array::from_fn(|i| 1e-4 * start[i].abs().max(1.0));
    let objective = |t: &[f64; D]| with_derivatives(&nll, t, &steps);
    // Told apart from a fit that runs out of steps: the remedy is another start.
    if objective(&start).is_none() {
        return Err(problem(format!(
            "the shape fit starts outside the shape's domain ({domain}): {}",
            named(names, &start)
        )));
    }
    let (theta, _) = minimise(objective, start).ok_or_else(|| {
        problem(format!(
            "the shape fit did not converge (started at {}): do the events have the shape's \
             form?",
            named(names, &start)
        ))
    })?;
    // `minimise` returns only points where it evaluated the objective, i.e. where θ, its
    // difference stencil and the shape are all inside the domain.
    let in_domain = "minimise returns a point of the domain";
    let (_, _, hessian) = objective(&theta).expect(in_domain);
    let errors: Option<[f64; D]> = (0..D)
        .map(|i| {
            let unit: [f64; D] = std::array::from_fn(|k| f64::from(u8::from(k == i)));
            solve(hessian, unit)
                .map(|column| column[i])
                .filter(|v| *v > 0.0)
                .map(f64::sqrt)
        })
        .collect::<Option<Vec<f64>>>()
        .map(|v| std::array::from_fn(|i| v[i]));
    let errors = errors.ok_or_else(|| {
        problem(format!(
            "the fitted shape ({}) is not a minimum (its Hessian is not positive definite): do \
             the events have the shape's form?",
            named(names, &theta)
        ))
    })?;
    Ok(FittedShape {
        shape: shape(&theta).expect(in_domain),
        parameters: theta,
        errors,
        events: fitted.len(),
        yield_in_square: yield_in_square(points, region),
    })
}

/// Value, gradient and Hessian of `f` at `x` by central differences with `steps`.
fn with_derivatives<const D: usize>(
    f: &impl Fn(&[f64; D]) -> Option<f64>,
    x: &[f64; D],
    steps: &[f64; D],
) -> Evaluation<D> {
    let at = |moves: &[(usize, f64)]| {
        let mut y = *x;
        for &(i, m) in moves {
            y[i] += m * steps[i];
        }
        f(&y)
    };
    let value = f(x)?;
    let mut grad = [0.0; D];
    let mut hess = [[0.0; D]; D];
    for i in 0..D {
        let (plus, minus) = (at(&[(i, 1.0)])?, at(&[(i, -1.0)])?);
        grad[i] = (plus - minus) / (2.0 * steps[i]);
        hess[i][i] = (plus - 2.0 * value + minus) / (steps[i] * steps[i]);
        for j in 0..i {
            let corners = [
                at(&[(i, 1.0), (j, 1.0)])?,
                at(&[(i, 1.0), (j, -1.0)])?,
                at(&[(i, -1.0), (j, 1.0)])?,
                at(&[(i, -1.0), (j, -1.0)])?,
            ];
            let h =
                (corners[0] - corners[1] - corners[2] + corners[3]) / (4.0 * steps[i] * steps[j]);
            hess[i][j] = h;
            hess[j][i] = h;
        }
    }
    Some((value, grad, hess))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::uncertainty::UncertaintyStudy;
    use rand::rngs::Xoshiro256PlusPlus;
    use rand::{RngExt, SeedableRng};

    const PAPER: &str = include_str!("../../../configs/uncertainty_paper.toml");

    fn paper() -> UncertaintyStudy {
        UncertaintyStudy::from_toml_str(PAPER, "paper").unwrap()
    }

    /// `n` events of `density` drawn by accept–reject in the square, of weight `w`.
    fn draw(n: usize, density: impl Fn(f64, f64) -> f64, ceiling: f64, w: f64) -> Vec<MassPoint> {
        draw_from(11, n, density, ceiling, w)
    }

    /// As [`draw`], from the random stream of `seed`.
    fn draw_from(
        seed: u64,
        n: usize,
        density: impl Fn(f64, f64) -> f64,
        ceiling: f64,
        w: f64,
    ) -> Vec<MassPoint> {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        let mut out = Vec::new();
        while out.len() < n {
            let (x, y) = (
                70.0 + 100.0 * rng.random::<f64>(),
                70.0 + 100.0 * rng.random::<f64>(),
            );
            if rng.random::<f64>() * ceiling < density(x, y) {
                out.push(MassPoint {
                    m1: x,
                    m2: y,
                    weight: w,
                });
            }
        }
        out
    }

    #[test]
    fn the_zz_shape_is_found_again_from_its_own_events() {
        let study = paper();
        let truth = study.zz_shape.unwrap();
        let points = draw(4000, |x, y| truth.density(x, y), 2.0, 0.016);
        // Start 5 GeV off in mass and 30 % off in the widths.
        let start = ZzShape {
            mass: truth.mass + 5.0,
            sigma_along: 1.3 * truth.sigma_along,
            sigma_across: 0.7 * truth.sigma_across,
            ..truth
        };
        let fit = fit_zz_shape(&points, &study.region, &start, "ZZ").unwrap();
        let want = [truth.mass, truth.sigma_along, truth.sigma_across];
        for i in 0..3 {
            let pull = (fit.parameters[i] - want[i]) / fit.errors[i];
            assert!(pull.abs() < 4.0, "{}: {fit:?}", ZZ_PARAMETERS[i]);
            assert!(fit.errors[i] < 0.05 * want[i], "{fit:?}");
        }
        // Every drawn event is in the square; the masks keep some out of the fit.
        assert!((fit.yield_in_square - 4000.0 * 0.016).abs() < 1e-9);
        assert!(fit.events < 4000);
    }

    #[test]
    fn the_qcd_slope_is_found_again_and_too_few_events_are_refused() {
        let study = paper();
        let truth = study.qcd_shape.unwrap();
        let points = draw(3000, |x, y| truth.symmetric_value(x, y), 2.0 * 1.4, 1.0);
        let fit = fit_qcd_shape(&points, &study.region, "QCD").unwrap();
        // The paper config's slope s_x = s_y = −0.006 and no logarithmic term; only the sums
        // are measurable, and those are what the fit's two parameters are.
        assert!(
            (fit.parameters[0] - truth.s_x).abs() < 4.0 * fit.errors[0],
            "{fit:?}"
        );
        assert!(fit.parameters[1].abs() < 4.0 * fit.errors[1], "{fit:?}");
        let e = fit_qcd_shape(&points[..5], &study.region, "qcd events with d > 0.98")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("qcd events with d > 0.98") && e.contains("too few"),
            "{e}"
        );
        let mut bad = points.clone();
        bad[3].m1 = f64::NAN;
        let e = fit_qcd_shape(&bad, &study.region, "QCD")
            .unwrap_err()
            .to_string();
        assert!(e.contains("not finite"), "{e}");
    }

    #[test]
    fn a_start_outside_the_domain_a_runaway_fit_and_a_saddle_are_named() {
        let study = paper();
        let truth = study.zz_shape.unwrap();
        let points = draw(200, |x, y| truth.density(x, y), 2.0, 0.016);
        let outside = ZzShape {
            mass: 200.0,
            ..truth
        };
        let e = fit_zz_shape(&points, &study.region, &outside, "zz events")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("zz events: the shape fit starts outside the shape's domain")
                && e.contains("mass = 200,"),
            "{e}"
        );
        // A ZZ peak fitted to 30 events with no peak (a selection that kept background):
        // the widths run away and the fit runs out of steps. A 40 GeV square keeps the
        // test's grid (and so its time) small.
        let small = Region {
            min: 70.0,
            max: 110.0,
            masks: Vec::new(),
        };
        let inside = |x: f64, y: f64| f64::from(u8::from(small.in_square(x, y)));
        let flat = draw_from(2, 30, inside, 1.0, 1.0);
        let start = ZzShape {
            mass: 90.0,
            ..truth
        };
        let e = fit_zz_shape(&flat, &small, &start, "zz events")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("zz events: the shape fit did not converge (started at mass = 90,"),
            "{e}"
        );
        // Copies of one event (duplicated rows): no shape of the family has a proper
        // minimum there.
        let one = MassPoint {
            m1: 90.0,
            m2: 85.0,
            weight: 1.0,
        };
        let e = fit_qcd_shape(&[one; 20], &small, "qcd events")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("qcd events: the fitted shape (s_x = s_y = ") && e.contains("not a minimum"),
            "{e}"
        );
    }
}
