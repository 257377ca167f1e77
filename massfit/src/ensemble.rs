//! Combining the three models (paper, "Model ensembling strategy").

use crate::grid::N_MASS_CLASSES;

/// The event-tagger score D_{h1h2→4b} of one model: the sum of its 136 mass-class scores
/// (`None` with fewer than 136 scores).
pub fn discriminant(scores: &[f32]) -> Option<f64> {
    let mass = scores.get(..N_MASS_CLASSES)?;
    Some(mass.iter().map(|&s| f64::from(s)).sum())
}

/// D_ens: the arithmetic mean of the models' D (`None` for no models).
pub fn ensemble_discriminant(ds: &[f64]) -> Option<f64> {
    (!ds.is_empty()).then(|| ds.iter().sum::<f64>() / ds.len() as f64)
}

/// m̂_ens: the midpoint of the two closest (Euclidean) per-model estimates (m̂1, m̂2); the
/// first pair wins ties. With one estimate, that estimate; `None` for none.
///
/// The points are used as given; pass them folded (m̂1 ≤ m̂2), as the fit reports them, so
/// the midpoint is folded too.
pub fn ensemble_mass(points: &[(f64, f64)]) -> Option<(f64, f64)> {
    let mut best: Option<(f64, (f64, f64))> = None;
    for (k, a) in points.iter().enumerate() {
        for b in &points[k + 1..] {
            let d = (a.0 - b.0).hypot(a.1 - b.1);
            if best.is_none_or(|(bd, _)| d < bd) {
                best = Some((d, (0.5 * (a.0 + b.0), 0.5 * (a.1 + b.1))));
            }
        }
    }
    best.map(|(_, m)| m).or_else(|| points.first().copied())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closest_pair_midpoint() {
        let pts = [(120.0, 130.0), (60.0, 180.0), (124.0, 126.0)];
        assert_eq!(ensemble_mass(&pts), Some((122.0, 128.0)));
        assert_eq!(ensemble_mass(&pts[..1]), Some((120.0, 130.0)));
        assert_eq!(ensemble_mass(&[]), None);
    }

    #[test]
    fn discriminants() {
        let mut s = vec![0.005f32; 138];
        s[136] = 0.3;
        let d = discriminant(&s).unwrap();
        assert!((d - 0.68).abs() < 1e-6);
        assert_eq!(discriminant(&s[..10]), None);
        assert_eq!(ensemble_discriminant(&[0.2, 0.4, 0.9]), Some(0.5));
        assert_eq!(ensemble_discriminant(&[]), None);
    }
}
