//! Colours: a categorical palette for processes and viridis for densities.

use plotters::style::RGBColor;

/// Ten distinguishable colours (matplotlib's "tab10"), reused cyclically.
const CATEGORIES: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// The colour of the k-th process.
pub fn category(k: usize) -> RGBColor {
    CATEGORIES[k % CATEGORIES.len()]
}

/// Viridis (matplotlib's default colour map) at eight evenly spaced points.
const VIRIDIS: [(f64, f64, f64); 8] = [
    (68.0, 1.0, 84.0),
    (70.0, 50.0, 127.0),
    (54.0, 92.0, 141.0),
    (39.0, 127.0, 143.0),
    (31.0, 162.0, 136.0),
    (74.0, 194.0, 110.0),
    (160.0, 219.0, 57.0),
    (254.0, 232.0, 37.0),
];

/// Viridis at `t` in [0, 1], linearly interpolated (clamped; NaN counts as 0).
pub fn density(t: f64) -> RGBColor {
    let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
    let x = t * (VIRIDIS.len() - 1) as f64;
    let k = (x.floor() as usize).min(VIRIDIS.len() - 2);
    let f = x - k as f64;
    let (a, b) = (VIRIDIS[k], VIRIDIS[k + 1]);
    let mix = |p: f64, q: f64| (p + f * (q - p)).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn viridis_ends_and_clamps() {
        assert_eq!(density(0.0), RGBColor(68, 1, 84));
        assert_eq!(density(1.0), RGBColor(254, 232, 37));
        assert_eq!(density(7.0), density(1.0));
        assert_eq!(density(f64::NAN), density(0.0));
        assert_eq!(category(10), category(0));
    }
}
