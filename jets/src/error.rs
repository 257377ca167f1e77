//! Errors of the clustering library.

/// Why a clustering could not be done.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum JetError {
    /// The radius is not in (0, 1000].
    #[error("jet radius {0} is not in (0, 1000]")]
    BadRadius(f64),
    /// The generalised-kt exponent is not finite.
    #[error("generalised-kt exponent {0} is not finite")]
    BadExponent(f64),
    /// An input momentum has a NaN or infinite component.
    #[error("particle {index} has a non-finite momentum ({px}, {py}, {pz}, {e})")]
    NonFinite {
        /// Index of the particle in the input.
        index: usize,
        /// Its px.
        px: f64,
        /// Its py.
        py: f64,
        /// Its pz.
        pz: f64,
        /// Its energy.
        e: f64,
    },
    /// More particles than the clustering's 32-bit indices can address.
    #[error("{0} particles are more than one clustering can take (at most 2^30)")]
    TooManyParticles(usize),
}
