//! The generator: one event at a time from its own random stream, events gathered into
//! Arrow record batches.

use arrow_array::RecordBatch;
use arrow_schema::SchemaRef;

use crate::ToyError;
use crate::columns::{BatchBuilder, schema};
use crate::constants::{PARTON_HT_ABS_ETA_MAX, PARTON_HT_PT_MIN};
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
        self.generate_numbered(first_event..end, n)
    }

    /// The events of the given numbers, in that order: the same events as `generate_batch`
    /// gives for them (what a generator-level filter keeps of a range).
    pub fn generate_events(&self, numbers: &[u64]) -> Result<RecordBatch, ToyError> {
        if let Some(&first_event) = numbers.iter().find(|&&e| i64::try_from(e).is_err()) {
            return Err(ToyError::EventRange { first_event, n: 1 });
        }
        self.generate_numbered(numbers.iter().copied(), numbers.len())
    }

    /// `n` events of the given numbers, each of which fits in i64.
    fn generate_numbered(
        &self,
        numbers: impl Iterator<Item = u64>,
        n: usize,
    ) -> Result<RecordBatch, ToyError> {
        let mut builder = BatchBuilder::new(self.process, n);
        let mut event = Event::default();
        let mut buffers = Buffers::default();
        for number in numbers {
            self.fill_event(number, &mut event, &mut buffers);
            builder.push(number as i64, &event)?;
        }
        builder.finish()
    }

    /// The pT of event `number`'s partons (hard process, extra radiation and gluon
    /// splittings, before fragmentation) with pT above `PARTON_HT_PT_MIN` and |eta| below
    /// `PARTON_HT_ABS_ETA_MAX`, highest first: what a generator-level filter
    /// ([`crate::PartonFilter`]) reads. It costs the hard process alone, a few per cent of a
    /// full event.
    pub fn parton_pts(&self, number: u64) -> Vec<f64> {
        let mut rng = EventRng::new(self.seed, self.process.index(), number);
        let mut event = Event::default();
        hard::generate(self.process, &mut rng, &mut event);
        let mut pts: Vec<f64> = event
            .partons
            .iter()
            .filter(|q| q.p.pt() > PARTON_HT_PT_MIN && q.p.eta().abs() < PARTON_HT_ABS_ETA_MAX)
            .map(|q| q.p.pt())
            .collect();
        pts.sort_by(|a, b| b.total_cmp(a));
        pts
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
