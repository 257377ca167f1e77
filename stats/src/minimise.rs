//! Damped Newton minimisation for the one- or two-parameter nuisance profiles.
//!
//! Why hand-written and not `argmin`: the objective has at most two parameters and analytic
//! first and second derivatives, so Newton converges quadratically in a handful of steps; a
//! backtracking line search and a fall-back to steepest descent (when the Hessian is not
//! positive definite) make it globally convergent to a local minimum. That is ~60 lines
//! against a dependency tree and a trait layer sized for large problems.

use crate::linalg::solve;

/// Value, gradient and Hessian of an objective at a point; `None` outside its domain.
pub(crate) type Evaluation<const D: usize> = Option<(f64, [f64; D], [[f64; D]; D])>;

/// Stop when every gradient component is below this.
const GRADIENT_TOLERANCE: f64 = 1e-10;
/// Stop when a step moves the point by less than this (in each coordinate).
const STEP_TOLERANCE: f64 = 1e-14;
/// Newton iterations before giving up.
const MAX_ITERATIONS: usize = 200;
/// Step halvings in one line search before giving up.
const MAX_HALVINGS: usize = 60;
/// Armijo sufficient-decrease constant.
const ARMIJO: f64 = 1e-4;

/// Minimises `f` from `start`; returns the minimum point and value, or `None` if the start is
/// outside the domain or the iteration limit is reached.
pub(crate) fn minimise<const D: usize>(
    f: impl Fn(&[f64; D]) -> Evaluation<D>,
    start: [f64; D],
) -> Option<([f64; D], f64)> {
    let mut x = start;
    let (mut value, mut grad, mut hess) = f(&x)?;
    for _ in 0..MAX_ITERATIONS {
        if grad.iter().all(|g| g.abs() < GRADIENT_TOLERANCE) {
            return Some((x, value));
        }
        let direction = descent_direction(&grad, hess);
        let slope: f64 = grad.iter().zip(&direction).map(|(g, d)| g * d).sum();
        let mut step = 1.0;
        let mut accepted = None;
        for _ in 0..MAX_HALVINGS {
            let trial: [f64; D] = std::array::from_fn(|i| x[i] + step * direction[i]);
            if let Some(eval) = f(&trial)
                && eval.0 <= value + ARMIJO * step * slope
            {
                accepted = Some((trial, eval));
                break;
            }
            step *= 0.5;
        }
        // Along a descent direction a tiny enough step always decreases f; if even 2⁻⁶⁰ of
        // the step does not, rounding dominates and x is the minimum to machine precision.
        let Some((trial, eval)) = accepted else {
            return Some((x, value));
        };
        let moved = trial
            .iter()
            .zip(&x)
            .all(|(a, b)| (a - b).abs() < STEP_TOLERANCE);
        x = trial;
        (value, grad, hess) = eval;
        if moved {
            return Some((x, value));
        }
    }
    None
}

/// The Newton direction −H⁻¹g where it points downhill, otherwise steepest descent −g.
fn descent_direction<const D: usize>(grad: &[f64; D], hess: [[f64; D]; D]) -> [f64; D] {
    let steepest = grad.map(|g| -g);
    match solve(hess, steepest) {
        Some(newton) if newton.iter().zip(grad).map(|(d, g)| d * g).sum::<f64>() < 0.0 => newton,
        _ => steepest,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_the_minimum_of_a_non_quadratic_function() {
        // f = exp(x) − 2x + (y − 1)⁴ + y²: minimum at x = ln 2, y solving 4(y−1)³ + 2y = 0.
        let f = |p: &[f64; 2]| {
            let [x, y] = *p;
            let value = x.exp() - 2.0 * x + (y - 1.0).powi(4) + y * y;
            let grad = [x.exp() - 2.0, 4.0 * (y - 1.0).powi(3) + 2.0 * y];
            let hess = [[x.exp(), 0.0], [0.0, 12.0 * (y - 1.0).powi(2) + 2.0]];
            Some((value, grad, hess))
        };
        let ([x, y], _) = minimise(f, [3.0, -2.0]).unwrap();
        assert!((x - 2f64.ln()).abs() < 1e-9);
        assert!((4.0 * (y - 1.0).powi(3) + 2.0 * y).abs() < 1e-9);
    }

    #[test]
    fn survives_a_concave_start_and_a_domain_boundary() {
        // f = x⁴ − x² has a concave region at 0⁺ and minima at ±1/√2; domain x > −0.5.
        let f = |p: &[f64; 1]| {
            let x = p[0];
            (x > -0.5).then(|| {
                (
                    x.powi(4) - x * x,
                    [4.0 * x.powi(3) - 2.0 * x],
                    [[12.0 * x * x - 2.0]],
                )
            })
        };
        let ([x], _) = minimise(f, [0.1]).unwrap();
        assert!((x - 0.5f64.sqrt()).abs() < 1e-9);
        assert!(minimise(f, [-1.0]).is_none());
    }
}
