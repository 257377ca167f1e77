//! Errors of the framework and of the modules that plug into it.
//!
//! Every error that reaches a user names where it happened: the module label and type, the
//! file, the column or the event. Modules report [`ModuleError`]; the framework wraps it in a
//! [`FrameworkError`] that adds the module label and the event number.

use arrow::error::ArrowError;

/// What a module reports when it cannot do its work.
///
/// The constructors take anything printable, so a library's typed error becomes a module error
/// with its message kept whole: `.map_err(ModuleError::config)?` while building,
/// `.map_err(ModuleError::batch)?` while processing.
#[derive(Debug, thiserror::Error)]
pub enum ModuleError {
    /// The module refuses its configuration while being built (a parameter out of range, a
    /// model or data file that cannot be read or does not fit): reported by `validate` with
    /// the job's other problems, before the first event is read.
    #[error("{0}")]
    Config(String),
    /// The module failed on the batch as a whole (a wrong column type, an unreadable input,
    /// an output that cannot be written, ...): the job stops.
    #[error("{0}")]
    Batch(String),
    /// The module failed on one event; with `on_error = "skip_event"` only that event is dropped.
    #[error("{message}")]
    Event {
        /// Row of the event in the batch the module was given.
        row: usize,
        /// What went wrong.
        message: String,
    },
}

impl ModuleError {
    /// A refusal of the module's configuration, at build time.
    pub fn config(message: impl std::fmt::Display) -> Self {
        ModuleError::Config(message.to_string())
    }

    /// A failure of the whole batch.
    pub fn batch(message: impl std::fmt::Display) -> Self {
        ModuleError::Batch(message.to_string())
    }

    /// A failure of the event at `row` of the batch the module was given.
    pub fn event(row: usize, message: impl std::fmt::Display) -> Self {
        ModuleError::Event {
            row,
            message: message.to_string(),
        }
    }

    /// The row of the failing event, if the error concerns one event.
    pub fn row(&self) -> Option<usize> {
        match self {
            ModuleError::Config(_) | ModuleError::Batch(_) => None,
            ModuleError::Event { row, .. } => Some(*row),
        }
    }
}

impl From<ArrowError> for ModuleError {
    fn from(e: ArrowError) -> Self {
        ModuleError::Batch(e.to_string())
    }
}

impl From<ColumnError> for ModuleError {
    fn from(e: ColumnError) -> Self {
        ModuleError::Batch(e.to_string())
    }
}

/// A column that is missing or not of the type a module reads it as.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ColumnError {
    /// No column of that name in the batch.
    #[error("column '{0}' is not in the batch")]
    Missing(String),
    /// The column exists with another type.
    #[error("column '{name}' is {found}, expected {expected}")]
    WrongType {
        /// Column name.
        name: String,
        /// The type the reader expected.
        expected: String,
        /// The type the column has.
        found: String,
    },
    /// A jagged column holds nulls among its values, which no physics reader accepts.
    #[error("column '{0}' holds null values inside its lists")]
    NullValues(String),
    /// A new column does not have one row per event.
    #[error("column '{name}' has {found} rows, the batch has {expected}")]
    WrongLength {
        /// Column name.
        name: String,
        /// Rows in the batch.
        expected: usize,
        /// Rows in the column.
        found: usize,
    },
}

/// The event an error is about: its number, and where it was read (`row 17 of FILE`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct EventPlace {
    /// The event number (the `event` column where the source has one).
    pub number: i64,
    /// The input and the event's place in it, where the source says.
    pub input: Option<String>,
}

impl EventPlace {
    /// An event known by its number only.
    pub fn number(number: i64) -> Self {
        EventPlace {
            number,
            input: None,
        }
    }
}

impl std::fmt::Display for EventPlace {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "event {}", self.number)?;
        match &self.input {
            Some(input) => write!(f, " ({input})"),
            None => Ok(()),
        }
    }
}

/// An error of a job: configuration, input, a module or an output.
#[derive(Debug, thiserror::Error)]
pub enum FrameworkError {
    /// The configuration is invalid; every problem found is listed, one per line.
    #[error("{}", .0.iter().map(|e| e.to_string()).collect::<Vec<_>>().join("\n"))]
    Config(Vec<ConfigError>),
    /// A module failed while processing events.
    // The message quotes the module's error, so it is not also a `source`: a chain printer
    // (anyhow's `{:#}`) would repeat it.
    #[error("module '{label}' ({type_name}){}: {error}", event.as_ref().map(|e| format!(", {e}")).unwrap_or_default())]
    Module {
        /// Label of the module in the config.
        label: String,
        /// Its type name.
        type_name: String,
        /// The event, when one event is to blame.
        event: Option<EventPlace>,
        /// What the module said.
        error: ModuleError,
    },
    /// The source could not deliver events.
    #[error("source ({type_name}): {error}")]
    Source {
        /// Source type name.
        type_name: String,
        /// What went wrong (names the file).
        error: ModuleError,
    },
    /// Writing a report or output failed.
    #[error("{0}")]
    Io(String),
}

/// One problem in a configuration, reported before the first event is read.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{place}: {message}")]
pub struct ConfigError {
    /// Where: `[process]`, `source`, `module 'label' (Type)`, `path 'name'`, ...
    pub place: String,
    /// What is wrong, with a suggestion where one helps.
    pub message: String,
}

impl ConfigError {
    /// A problem at `place`.
    pub fn new(place: impl Into<String>, message: impl Into<String>) -> Self {
        ConfigError {
            place: place.into(),
            message: message.into(),
        }
    }
}

/// The closest of `candidates` to `word`, if it is close enough to be a likely typo.
pub fn nearest<'a>(word: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    candidates
        .into_iter()
        .map(|c| (strsim::jaro_winkler(word, c), c))
        .filter(|(score, _)| *score > 0.8)
        .max_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, c)| c)
}

/// " (did you mean 'x'?)" when a near candidate exists, else "".
pub fn did_you_mean<'a>(word: &str, candidates: impl IntoIterator<Item = &'a str>) -> String {
    nearest(word, candidates)
        .map(|c| format!(" (did you mean '{c}'?)"))
        .unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn suggests_close_names_only() {
        assert_eq!(nearest("radus", ["radius", "pt_min"]), Some("radius"));
        assert_eq!(nearest("zzz", ["radius", "pt_min"]), None);
        assert_eq!(
            did_you_mean("thresold", ["threshold"]),
            " (did you mean 'threshold'?)"
        );
    }

    #[test]
    fn module_error_names_label_and_event() {
        let e = FrameworkError::Module {
            label: "cut".into(),
            type_name: "Cut".into(),
            event: Some(EventPlace::number(42)),
            error: ModuleError::event(3, "column 'x' is NaN"),
        };
        assert_eq!(
            e.to_string(),
            "module 'cut' (Cut), event 42: column 'x' is NaN"
        );
        let e = FrameworkError::Module {
            label: "ak4".into(),
            type_name: "AntiKt".into(),
            event: Some(EventPlace {
                number: 7,
                input: Some("row 7 of data/a.parquet".into()),
            }),
            error: ModuleError::event(0, "entry 3 of 'part_px' is NaN"),
        };
        assert_eq!(
            e.to_string(),
            "module 'ak4' (AntiKt), event 7 (row 7 of data/a.parquet): entry 3 of 'part_px' is NaN"
        );
    }
}
