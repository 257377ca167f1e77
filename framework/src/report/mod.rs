//! End-of-job reports: the cut-flow (TrigReport) and the timing (TimeReport).

mod table;
mod time;
mod trig;

pub use table::Table;
pub use time::{ModuleTime, TimeReport};
pub use trig::{EndModuleReport, ModuleInPath, PathReport, SkippedFile, TrigReport};
