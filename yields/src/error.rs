//! What can go wrong between a samples file, the ntuples and a query, each naming its origin.

/// An error of the yields tools.
#[derive(Debug, thiserror::Error)]
pub enum YieldsError {
    /// The samples file is unreadable or wrong.
    #[error("{file}: {message}")]
    Samples {
        /// The samples file.
        file: String,
        /// What is wrong.
        message: String,
    },
    /// Input files that cannot be found or read as ntuples.
    #[error("table '{table}': {message}")]
    Input {
        /// The table being registered.
        table: String,
        /// What is wrong (names the file or pattern).
        message: String,
    },
    /// A query that fails to plan or run.
    #[error("query '{query}': {message}")]
    Query {
        /// The query's name, or its text shortened.
        query: String,
        /// DataFusion's message.
        message: String,
    },
    /// A result that does not have the columns a tool needs.
    #[error("{0}")]
    Result(String),
    /// A result or plot that cannot be written.
    #[error("output: {0}")]
    Output(String),
    /// A statistics error (invalid counts or thresholds).
    #[error(transparent)]
    Stats(#[from] hh4b_stats::StatsError),
}

/// Results of the yields tools.
pub type Result<T> = std::result::Result<T, YieldsError>;
