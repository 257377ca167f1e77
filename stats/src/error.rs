//! The one error type of the statistics library.

use std::path::PathBuf;

/// What can go wrong in a statistics computation; every variant says which input was bad.
#[derive(Debug, thiserror::Error)]
pub enum StatsError {
    /// An input number is outside its domain (negative yield, NaN, zero background, ...).
    #[error("invalid {name} = {value}: {reason}")]
    InvalidInput {
        /// Which quantity was bad, as the caller would name it.
        name: &'static str,
        /// The offending value.
        value: f64,
        /// The condition it violates.
        reason: &'static str,
    },
    /// Two inputs that must agree in length do not.
    #[error("length mismatch: {what} has {got} entries, expected {expected}")]
    LengthMismatch {
        /// Which array was too long or too short.
        what: String,
        /// Its length.
        got: usize,
        /// The length it must have.
        expected: usize,
    },
    /// The benchmark points do not determine the coefficients of a parameterisation.
    #[error("{process} benchmark points are degenerate: the linear system is singular")]
    Singular {
        /// `"ggF"` or `"VBF"`.
        process: &'static str,
    },
    /// The wrong number of benchmark points for a parameterisation.
    #[error("{process} needs exactly {expected} benchmark yields, the file has {got}")]
    BenchmarkCount {
        /// `"ggF"` or `"VBF"`.
        process: &'static str,
        /// How many the parameterisation needs.
        expected: usize,
        /// How many were given.
        got: usize,
    },
    /// The yields file could not be read.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The yields file is not valid TOML or has unknown or missing keys; the message names them.
    #[error("{origin}: {source}")]
    Toml {
        /// The file, or `"yields"` for an in-memory string.
        origin: String,
        /// The parser's message (it names the unknown key and the line).
        source: toml::de::Error,
    },
    /// An uncertainty study's inputs or toys are unusable; the message names every problem.
    #[error("{origin}: {message}")]
    Study {
        /// The study file, or what was being done.
        origin: String,
        /// What is wrong.
        message: String,
    },
    /// The profile-likelihood minimiser did not converge.
    #[error("profile fit did not converge at kappa_lambda = {kl}")]
    NoConvergence {
        /// The point of the scan.
        kl: f64,
    },
}

/// Result alias of this crate.
pub type Result<T> = std::result::Result<T, StatsError>;

/// Checks that `value` is finite and positive; `name` is how the error will call it.
pub(crate) fn positive(name: &'static str, value: f64) -> Result<f64> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(StatsError::InvalidInput {
            name,
            value,
            reason: "must be finite and > 0",
        })
    }
}

/// Checks that `value` is finite and not negative; `name` is how the error will call it.
pub(crate) fn non_negative(name: &'static str, value: f64) -> Result<f64> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(StatsError::InvalidInput {
            name,
            value,
            reason: "must be finite and >= 0",
        })
    }
}

/// Checks that `value` is finite; `name` is how the error will call it.
pub(crate) fn finite(name: &'static str, value: f64) -> Result<f64> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(StatsError::InvalidInput {
            name,
            value,
            reason: "must be finite",
        })
    }
}
