//! The generator: one event at a time from its own random stream, events gathered into
//! Arrow record batches.

use arrow_array::RecordBatch;
use arrow_schema::SchemaRef;

use crate::ToyError;
use crate::columns::{BatchBuilder, schema};
use crate::decays::{Buffers, decay_unstable};
use crate::event::Event;
use crate::fragmentation::hadronize;
use crate::process::Process;
use crate::sampling::EventRng;
use crate::{detector, hard, pileup};

/// A toy event generator for one process and seed. It holds no state between events, so it is
/// `Send + Sync`, cheap to copy, and any split of an event range gives the same events.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Generator {
    process: Process,
    seed: u64,
}

impl Generator {
    /// A generator of `process` events under `seed`.
    pub fn new(process: Process, seed: u64) -> Self {
        Generator { process, seed }
    }

    /// The process it generates.
    pub fn process(&self) -> Process {
        self.process
    }

    /// The seed.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// The schema of every batch: all columns, in a fixed order.
    pub fn schema() -> SchemaRef {
        schema()
    }

    /// Events numbered first_event .. first_event+n; each event depends only on (seed, process,
    /// event number).
    pub fn generate_batch(&self, first_event: u64, n: usize) -> Result<RecordBatch, ToyError> {
        let range_error = || ToyError::EventRange { first_event, n };
        let end = first_event
            .checked_add(n as u64)
            .filter(|end| i64::try_from(*end).is_ok())
            .ok_or_else(range_error)?;
        let mut builder = BatchBuilder::new(self.process, n);
        let mut event = Event::default();
        let mut buffers = Buffers::default();
        for number in first_event..end {
            self.fill_event(number, &mut event, &mut buffers);
            // `end` fits in i64, so every event number does.
            builder.push(number as i64, &event)?;
        }
        builder.finish()
    }

    /// Generates event `number` into `event`.
    pub(crate) fn fill_event(&self, number: u64, event: &mut Event, buffers: &mut Buffers) {
        let mut rng = EventRng::new(self.seed, self.process.index(), number);
        event.clear();
        hard::generate(self.process, &mut rng, event);
        hadronize(&mut rng, event);
        pileup::add_soft_remnant(&mut rng, &mut event.particles);
        decay_unstable(&mut rng, event, buffers);
        detector::reconstruct(&mut rng, &mut event.particles);
    }
}
