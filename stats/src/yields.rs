//! The yields file: benchmark signal yields, the background and the uncertainty schemes, as in
//! the paper's table "Event yields ..." (appendix "Event yield configuration").
//!
//! ```toml
//! background = 32.654
//! [[ggf]]
//! kl = 1.0
//! kt = 1.0
//! yield = 20.511
//! [[vbf]]
//! cv = 1.0
//! c2v = 1.0
//! kl = 1.0
//! yield = 0.118
//! [[scheme]]
//! name = "realistic"
//! signal = 0.2
//! background = 0.1
//! ```
//!
//! Unknown keys are errors that name the key (serde's `deny_unknown_fields`), so a typo such as
//! `yeild` cannot silently fall back to a default.

use std::path::Path;

use serde::Deserialize;

use crate::error::{Result, StatsError, finite, non_negative, positive};

/// One ggF benchmark sample: its couplings and its expected yield in the signal region.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GgfBenchmark {
    /// κλ of the sample.
    pub kl: f64,
    /// κt of the sample.
    pub kt: f64,
    /// Expected events after the full selection.
    #[serde(rename = "yield")]
    pub events: f64,
}

/// One VBF benchmark sample: its couplings and its expected yield in the signal region.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VbfBenchmark {
    /// C_V of the sample.
    pub cv: f64,
    /// C_2V of the sample.
    pub c2v: f64,
    /// κλ of the sample.
    pub kl: f64,
    /// Expected events after the full selection.
    #[serde(rename = "yield")]
    pub events: f64,
}

/// Relative normalisation uncertainties of one scheme (the paper's "optimistic", ...).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scheme {
    /// Label used in reports.
    pub name: String,
    /// Relative signal uncertainty σ_s/s (0.2 = 20%).
    pub signal: f64,
    /// Relative background uncertainty σ_b/b.
    pub background: f64,
}

/// The contents of a yields file.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct YieldTable {
    /// Total expected background in the signal region.
    pub background: f64,
    /// ggF benchmark samples (three for the 3-term parameterisation).
    #[serde(default)]
    pub ggf: Vec<GgfBenchmark>,
    /// VBF benchmark samples (six for the 6-term parameterisation, or none).
    #[serde(default)]
    pub vbf: Vec<VbfBenchmark>,
    /// Uncertainty schemes to evaluate.
    #[serde(default)]
    pub scheme: Vec<Scheme>,
}

impl YieldTable {
    /// Parses and validates a yields file given as a string; `origin` names it in errors.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self> {
        let table: YieldTable = toml::from_str(text).map_err(|source| StatsError::Toml {
            origin: origin.to_string(),
            source,
        })?;
        table.validate()?;
        Ok(table)
    }

    /// Reads, parses and validates the yields file at `path`.
    pub fn from_path(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|source| StatsError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_toml_str(&text, &path.display().to_string())
    }

    /// The scheme called `name`, if the file defines one.
    pub fn scheme(&self, name: &str) -> Option<&Scheme> {
        self.scheme.iter().find(|s| s.name == name)
    }

    /// Rejects values TOML accepts but physics does not (nan, inf, negative yields).
    fn validate(&self) -> Result<()> {
        positive("background", self.background)?;
        for g in &self.ggf {
            finite("ggf.kl", g.kl)?;
            finite("ggf.kt", g.kt)?;
            non_negative("ggf.yield", g.events)?;
        }
        for v in &self.vbf {
            finite("vbf.cv", v.cv)?;
            finite("vbf.c2v", v.c2v)?;
            finite("vbf.kl", v.kl)?;
            non_negative("vbf.yield", v.events)?;
        }
        for s in &self.scheme {
            non_negative("scheme.signal", s.signal)?;
            non_negative("scheme.background", s.background)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_the_committed_paper_table() {
        let t = YieldTable::from_toml_str(crate::PAPER_YIELDS, "paper_yields.toml").unwrap();
        assert_eq!(t.background, 32.654);
        assert_eq!(t.ggf.len(), 3);
        assert_eq!(t.vbf.len(), 6);
        assert_eq!(t.ggf[0].events, 20.511);
        assert_eq!(t.vbf[4].cv, 0.5);
        let realistic = t.scheme("realistic").unwrap();
        assert_eq!((realistic.signal, realistic.background), (0.2, 0.1));
    }

    #[test]
    fn unknown_key_is_an_error_naming_it() {
        let text = "background = 1.0\n[[ggf]]\nkl = 1.0\nkt = 1.0\nyeild = 2.0\n";
        let err = YieldTable::from_toml_str(text, "x.toml")
            .unwrap_err()
            .to_string();
        assert!(err.contains("yeild"), "{err}");
        let err = YieldTable::from_toml_str("background = 1.0\nsignal = 2.0\n", "x.toml")
            .unwrap_err()
            .to_string();
        assert!(err.contains("signal"), "{err}");
    }

    #[test]
    fn missing_key_is_an_error() {
        let err = YieldTable::from_toml_str("[[ggf]]\nkl = 1.0\nkt = 1.0\nyield = 2.0\n", "x")
            .unwrap_err()
            .to_string();
        assert!(err.contains("background"), "{err}");
    }

    #[test]
    fn unphysical_values_are_errors() {
        for text in [
            "background = 0.0",
            "background = nan",
            "background = 1.0\n[[ggf]]\nkl = 1.0\nkt = 1.0\nyield = -2.0\n",
            "background = 1.0\n[[vbf]]\ncv = inf\nc2v = 1.0\nkl = 1.0\nyield = 2.0\n",
            "background = 1.0\n[[scheme]]\nname = \"x\"\nsignal = -0.1\nbackground = 0.1\n",
        ] {
            assert!(YieldTable::from_toml_str(text, "x").is_err(), "{text}");
        }
    }

    #[test]
    fn missing_file_is_an_error_naming_it() {
        let err = YieldTable::from_path(Path::new("/nonexistent/yields.toml")).unwrap_err();
        assert!(err.to_string().contains("/nonexistent/yields.toml"));
    }
}
