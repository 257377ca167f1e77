//! Sources and outputs: Parquet, ROOT and Delphes files and the built-in toy generator.

pub mod delphes_source;
mod inputs;
pub mod parquet_output;
pub mod parquet_source;
pub mod root_source;
pub mod toy_source;

pub use delphes_source::DelphesSource;
pub use inputs::OnBadFile;
pub use parquet_output::ParquetOutput;
pub use parquet_source::ParquetSource;
pub use root_source::RootSource;
pub use toy_source::ToySource;
