//! A histogram axis (its title and bin edges) and the binning parameters configs give it.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// One axis: a title with units (for the plots) and strictly increasing bin edges. Bins are
/// half-open, [lo, hi).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Axis {
    /// Axis title with units, e.g. "m̂(h₁) [GeV]".
    pub title: String,
    /// Bin edges, strictly increasing, at least two.
    pub edges: Vec<f64>,
}

impl Axis {
    /// An axis with the given edges; they must be finite, strictly increasing, at least two.
    pub fn new(title: impl Into<String>, edges: Vec<f64>) -> Result<Self, String> {
        let ok = edges.len() >= 2
            && edges.iter().all(|e| e.is_finite())
            && edges.windows(2).all(|w| w[0] < w[1]);
        if !ok {
            return Err("bin edges must be finite, strictly increasing and at least two".into());
        }
        Ok(Axis {
            title: title.into(),
            edges,
        })
    }

    /// `bins` equal bins over [lo, hi).
    pub fn uniform(
        title: impl Into<String>,
        bins: usize,
        lo: f64,
        hi: f64,
    ) -> Result<Self, String> {
        if bins == 0 {
            return Err("bins must be at least 1".into());
        }
        let step = (hi - lo) / bins as f64;
        Self::new(title, (0..=bins).map(|k| lo + step * k as f64).collect())
    }

    /// Number of bins.
    pub fn bins(&self) -> usize {
        self.edges.len() - 1
    }

    /// The bin holding `x`; `None` outside [first edge, last edge) and for NaN.
    pub fn index(&self, x: f64) -> Option<usize> {
        let (lo, hi) = (self.edges[0], self.edges[self.bins()]);
        // Written so that NaN fails the test.
        if !(x >= lo && x < hi) {
            return None;
        }
        Some(self.edges[1..].partition_point(|&e| e <= x))
    }

    /// The first and last edge.
    pub fn range(&self) -> (f64, f64) {
        (self.edges[0], self.edges[self.bins()])
    }
}

/// Binning of a histogram axis in a config: `bins` and `range`, or explicit `edges`.
#[derive(Debug, Clone, Default, Serialize, Deserialize, JsonSchema)]
pub struct BinningParams {
    /// Number of equal bins over `range`.
    #[serde(default)]
    pub bins: Option<usize>,
    /// Lower and upper edge of the axis, [min, max].
    #[serde(default)]
    pub range: Option<[f64; 2]>,
    /// Explicit bin edges (instead of `bins` and `range`).
    #[serde(default)]
    pub edges: Option<Vec<f64>>,
}

impl BinningParams {
    /// The axis these parameters describe; `default` (bins, min, max) fills what is not given.
    pub fn axis(&self, title: &str, default: Option<(usize, f64, f64)>) -> Result<Axis, String> {
        match (&self.edges, self.bins, self.range) {
            (Some(_), Some(_), _) | (Some(_), _, Some(_)) => {
                Err("give either edges or bins and range, not both".into())
            }
            (Some(edges), None, None) => Axis::new(title, edges.clone()),
            (None, bins, range) => {
                let bins = bins.or(default.map(|d| d.0));
                let range = range.or(default.map(|d| [d.1, d.2]));
                match (bins, range) {
                    (Some(bins), Some([lo, hi])) => Axis::uniform(title, bins, lo, hi),
                    _ => Err("give bins and range, or edges".into()),
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bins_are_half_open_and_nan_is_outside() {
        let a = Axis::uniform("x", 4, 0.0, 4.0).unwrap();
        assert_eq!(a.index(0.0), Some(0));
        assert_eq!(a.index(3.999), Some(3));
        assert_eq!(a.index(4.0), None);
        assert_eq!(a.index(-0.1), None);
        assert_eq!(a.index(f64::NAN), None);
        let b = Axis::new("x", vec![0.0, 1.0, 10.0]).unwrap();
        assert_eq!(b.index(5.0), Some(1));
        assert!(Axis::new("x", vec![1.0, 1.0]).is_err());
        assert!(Axis::uniform("x", 0, 0.0, 1.0).is_err());
    }

    #[test]
    fn binning_parameters_with_defaults() {
        let p = BinningParams::default();
        assert_eq!(p.axis("m", Some((16, 40.0, 200.0))).unwrap().bins(), 16);
        assert!(p.axis("m", None).is_err());
        let p = BinningParams {
            bins: Some(2),
            edges: Some(vec![0.0, 1.0]),
            ..Default::default()
        };
        assert!(p.axis("m", None).unwrap_err().contains("not both"));
    }
}
