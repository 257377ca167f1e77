//! The ZZ shape of the uncertainty fit on the (m_h1, m_h2) plane, the fit region with its
//! masks, and the shapes' integrals (the QCD shape is the mass fit's smooth background,
//! [`hh4b_massfit::Background`], B(x, y) + B(y, x)) (paper, Supplementary Material, "Determination of uncertainty
//! schemes").

use hh4b_massfit::{Tails, double_sided_crystal_ball as dcb};
use serde::Deserialize;
use std::f64::consts::FRAC_1_SQRT_2;

/// An ellipse with its axes along (`a`) and across (`b`) the diagonal m1 = m2, as the SQL
/// function `in_ellipse` of the yields tables.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Ellipse {
    /// Its centre (m1, m2) in GeV.
    pub centre: [f64; 2],
    /// Semi-axis along the diagonal, GeV.
    pub a: f64,
    /// Semi-axis across the diagonal, GeV.
    pub b: f64,
}

/// As messages name a window: its centre and semi-axes.
impl std::fmt::Display for Ellipse {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let [x, y] = self.centre;
        write!(f, "centre ({x}, {y}), a = {}, b = {} GeV", self.a, self.b)
    }
}

impl Ellipse {
    /// Whether (x, y) lies inside: (u/a)² + (v/b)² < 1 with u along and v across the diagonal.
    pub fn contains(&self, x: f64, y: f64) -> bool {
        let (dx, dy) = (x - self.centre[0], y - self.centre[1]);
        let u = (dx + dy) * FRAC_1_SQRT_2;
        let v = (dy - dx) * FRAC_1_SQRT_2;
        (u / self.a).powi(2) + (v / self.b).powi(2) < 1.0
    }
}

/// The fit region: the square [min, max]² less the masked ellipses.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Region {
    /// Lower edge of both masses, GeV.
    pub min: f64,
    /// Upper edge of both masses, GeV.
    pub max: f64,
    /// Regions left out of the fit (the paper's (m_Z, m_H), (m_H, m_Z) and (m_H, m_H)).
    #[serde(default)]
    pub masks: Vec<Ellipse>,
}

impl Region {
    /// Whether (x, y) is in the square.
    pub fn in_square(&self, x: f64, y: f64) -> bool {
        (self.min..self.max).contains(&x) && (self.min..self.max).contains(&y)
    }

    /// Whether (x, y) is in the square and outside every mask.
    pub fn in_fit(&self, x: f64, y: f64) -> bool {
        self.in_square(x, y) && !self.masks.iter().any(|m| m.contains(x, y))
    }
}

/// The ZZ shape: a 2D DCB centred at (m, m) on the diagonal, one DCB along and one across
/// it, made symmetric under m1 ↔ m2 as the paper's signal model (DCB(x, y) + DCB(y, x)).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ZzShape {
    /// The peak's position on the diagonal, GeV: the centre is (mass, mass).
    pub mass: f64,
    /// Core width along the diagonal, GeV.
    pub sigma_along: f64,
    /// Core width across the diagonal, GeV.
    pub sigma_across: f64,
    /// Tails of the DCB along the diagonal.
    pub tails_along: Tails,
    /// Tails of the DCB across the diagonal.
    pub tails_across: Tails,
}

impl ZzShape {
    fn one_side(&self, x: f64, y: f64) -> f64 {
        let (dx, dy) = (x - self.mass, y - self.mass);
        let u = (dx + dy) * FRAC_1_SQRT_2;
        let v = (dy - dx) * FRAC_1_SQRT_2;
        dcb(u / self.sigma_along, &self.tails_along)
            * dcb(v / self.sigma_across, &self.tails_across)
    }

    /// The unnormalised density at (x, y).
    pub fn density(&self, x: f64, y: f64) -> f64 {
        self.one_side(x, y) + self.one_side(y, x)
    }
}

/// Cells per GeV of the integration grid: midpoints of 0.25 GeV cells, so a mask's edge is
/// placed to 0.25 GeV (its area to a fraction of a percent for the paper's 15 × 10 GeV
/// ellipses; the fit and the toys see the same masks exactly).
pub const CELLS_PER_GEV: f64 = 4.0;

/// A shape's integrals over the square, the fit region and named windows, and its largest
/// value in the fit region (for accept–reject sampling).
#[derive(Debug, Clone, PartialEq)]
pub struct Integrals {
    /// Over the square [min, max]².
    pub square: f64,
    /// Over the fit region (the square less the masks).
    pub fit: f64,
    /// Over each window, in the order asked for.
    pub windows: Vec<f64>,
    /// The largest density on the grid in the fit region.
    pub max_in_fit: f64,
    /// The smallest density on the grid in the square, and where.
    pub min_in_square: (f64, f64, f64),
}

/// Integrates `density` over `region` and `windows` by the midpoint rule on the grid.
pub fn integrate(
    density: impl Fn(f64, f64) -> f64,
    region: &Region,
    windows: &[Ellipse],
) -> Integrals {
    let cells = ((region.max - region.min) * CELLS_PER_GEV).round().max(1.0) as usize;
    let width = (region.max - region.min) / cells as f64;
    let area = width * width;
    let mut out = Integrals {
        square: 0.0,
        fit: 0.0,
        windows: vec![0.0; windows.len()],
        max_in_fit: 0.0,
        min_in_square: (f64::INFINITY, 0.0, 0.0),
    };
    for i in 0..cells {
        let x = region.min + (i as f64 + 0.5) * width;
        for j in 0..cells {
            let y = region.min + (j as f64 + 0.5) * width;
            let f = density(x, y);
            out.square += f * area;
            if f < out.min_in_square.0 || f.is_nan() {
                out.min_in_square = (f, x, y);
            }
            if region.in_fit(x, y) {
                out.fit += f * area;
                out.max_in_fit = out.max_in_fit.max(f);
            }
            for (w, window) in out.windows.iter_mut().zip(windows) {
                if window.contains(x, y) {
                    *w += f * area;
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use hh4b_massfit::Background;

    const TAILS: Tails = Tails {
        alpha_lo: 1.5,
        n_lo: 5.0,
        alpha_hi: 1.5,
        n_hi: 5.0,
    };

    #[test]
    fn ellipse_axes_lie_along_and_across_the_diagonal() {
        let e = Ellipse {
            centre: [125.0, 125.0],
            a: 15.0,
            b: 10.0,
        };
        // 14 GeV along the diagonal is inside, 14 GeV across it is not (as `in_ellipse`).
        let d = 14.0 * FRAC_1_SQRT_2;
        assert!(e.contains(125.0 + d, 125.0 + d));
        assert!(!e.contains(125.0 + d, 125.0 - d));
        assert!(e.contains(125.0 + 0.6 * d, 125.0 - 0.6 * d));
    }

    #[test]
    fn shapes_are_symmetric_and_peak_where_they_should() {
        let zz = ZzShape {
            mass: 91.0,
            sigma_along: 12.0,
            sigma_across: 6.0,
            tails_along: TAILS,
            tails_across: Tails {
                alpha_hi: 0.8,
                ..TAILS
            },
        };
        let qcd = Background {
            amplitude: 1.0,
            x_c: 120.0,
            y_c: 120.0,
            s_x: -0.01,
            s_y: 0.002,
            l_x: 0.1,
            l_y: 0.0,
        };
        for (x, y) in [(80.0, 95.0), (101.0, 77.0), (150.0, 90.0)] {
            assert!((zz.density(x, y) - zz.density(y, x)).abs() < 1e-15);
            assert!((qcd.symmetric_value(x, y) - qcd.symmetric_value(y, x)).abs() < 1e-15);
        }
        assert!(zz.density(91.0, 91.0) > zz.density(95.0, 95.0));
        assert!(zz.density(95.0, 95.0) > zz.density(95.0, 87.0));
    }

    #[test]
    fn integrals_of_a_flat_density_are_areas() {
        let window = Ellipse {
            centre: [120.0, 120.0],
            a: 15.0,
            b: 10.0,
        };
        let region = Region {
            min: 70.0,
            max: 170.0,
            masks: vec![window],
        };
        let i = integrate(|_, _| 1.0, &region, &[window]);
        let ellipse = std::f64::consts::PI * 15.0 * 10.0;
        assert!((i.square - 10_000.0).abs() < 1e-6);
        assert!(
            (i.windows[0] - ellipse).abs() / ellipse < 0.005,
            "{}",
            i.windows[0]
        );
        assert!((i.fit + i.windows[0] - i.square).abs() < 1e-6);
        assert_eq!(i.max_in_fit, 1.0);
    }
}
