//! A progress bar with events/s and ETA, shown only on a terminal.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;

/// Progress of the event loop on stderr; silent when disabled or not on a terminal.
pub(crate) struct Progress(Option<ProgressBar>);

impl Progress {
    /// A bar for `total` events (a spinner when unknown).
    pub fn new(enabled: bool, total: Option<u64>) -> Self {
        if !enabled || !std::io::stderr().is_terminal() {
            return Progress(None);
        }
        let bar = match total {
            Some(t) => ProgressBar::with_draw_target(Some(t), ProgressDrawTarget::stderr()),
            None => ProgressBar::new_spinner(),
        };
        let template = if total.is_some() {
            "{bar:40} {pos}/{len} events  {per_sec}  ETA {eta}"
        } else {
            "{spinner} {pos} events  {per_sec}"
        };
        if let Ok(style) = ProgressStyle::with_template(template) {
            bar.set_style(style);
        }
        Progress(Some(bar))
    }

    /// Adds processed events.
    pub fn advance(&self, events: u64) {
        if let Some(bar) = &self.0 {
            bar.inc(events);
        }
    }

    /// Removes the bar.
    pub fn finish(&self) {
        if let Some(bar) = &self.0 {
            bar.finish_and_clear();
        }
    }
}
