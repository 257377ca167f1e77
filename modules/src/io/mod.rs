//! Sources and outputs: Parquet files and the built-in toy generator.

pub mod parquet_output;
pub mod parquet_source;
pub mod toy_source;

pub use parquet_output::ParquetOutput;
pub use parquet_source::ParquetSource;
pub use toy_source::ToySource;
