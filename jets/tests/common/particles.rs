//! Reading the particles of a Parquet file made by `hh4b generate` into pseudojets; shared by
//! the FastJet comparison test and the clustering benchmark example.

use arrow::array::{Array, Float32Array, ListArray};
use hh4b_jets::PseudoJet;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;

/// The particles (`part_px`, `part_py`, `part_pz`, `part_energy`) of every event of `path`.
pub fn read_particles(path: &str) -> Vec<Vec<PseudoJet>> {
    let file = std::fs::File::open(path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let reader = ParquetRecordBatchReaderBuilder::try_new(file)
        .and_then(|b| b.build())
        .unwrap_or_else(|e| panic!("{path}: {e}"));
    let mut events = Vec::new();
    for batch in reader {
        let batch = batch.unwrap_or_else(|e| panic!("{path}: {e}"));
        let lists: Vec<&ListArray> = ["part_px", "part_py", "part_pz", "part_energy"]
            .iter()
            .map(|c| {
                batch
                    .column_by_name(c)
                    .and_then(|a| a.as_any().downcast_ref())
                    .unwrap_or_else(|| panic!("{path}: no List<Float32> column {c}"))
            })
            .collect();
        for row in 0..batch.num_rows() {
            let v: Vec<Float32Array> = lists
                .iter()
                .map(|l| {
                    l.value(row)
                        .as_any()
                        .downcast_ref::<Float32Array>()
                        .unwrap()
                        .clone()
                })
                .collect();
            events.push(
                (0..v[0].len())
                    .map(|i| {
                        let c = |k: usize| v[k].value(i) as f64;
                        PseudoJet::new(c(0), c(1), c(2), c(3))
                    })
                    .collect(),
            );
        }
    }
    events
}
