//! The event-level ParT classifier (`ParTClassifier`) and the event features its data config
//! reads (`EventFeatures`).

pub mod classifier;
pub mod event_features;

pub use classifier::{ParTClassifier, ParTClassifierParams};
pub use event_features::{EventFeatures, EventFeaturesParams};
