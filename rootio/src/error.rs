//! Errors of the ROOT reader; each names the file and, where there is one, the tree or branch.

use std::path::{Path, PathBuf};

/// What went wrong while reading a ROOT file.
#[derive(Debug, thiserror::Error)]
pub enum RootError {
    /// The file could not be read (missing, unreadable, too short).
    #[error("{file}: {message}")]
    File {
        /// The file.
        file: PathBuf,
        /// What is wrong with it.
        message: String,
    },
    /// The file has no tree of that name.
    #[error("{file}: no tree '{tree}'{hint}")]
    NoTree {
        /// The file.
        file: PathBuf,
        /// The tree asked for.
        tree: String,
        /// The trees it has, or a suggestion.
        hint: String,
    },
    /// The tree has no branch of that name.
    #[error("{file}: tree '{tree}' has no branch '{branch}'{hint}")]
    NoBranch {
        /// The file.
        file: PathBuf,
        /// The tree.
        tree: String,
        /// The branch asked for.
        branch: String,
        /// A suggestion (" (did you mean 'x'?)") or nothing.
        hint: String,
    },
    /// A branch could not be read or decoded.
    #[error("{file}: branch '{branch}': {message}")]
    Branch {
        /// The file.
        file: PathBuf,
        /// The branch.
        branch: String,
        /// What is wrong.
        message: String,
    },
}

impl RootError {
    /// A problem with the file as a whole.
    pub fn file(file: &Path, message: impl Into<String>) -> Self {
        RootError::File {
            file: file.to_path_buf(),
            message: message.into(),
        }
    }

    /// A problem with one branch.
    pub fn branch(file: &Path, branch: &str, message: impl Into<String>) -> Self {
        RootError::Branch {
            file: file.to_path_buf(),
            branch: branch.to_string(),
            message: message.into(),
        }
    }
}

/// The reader's result type.
pub type Result<T> = std::result::Result<T, RootError>;
