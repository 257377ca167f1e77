//! Where in a config a problem is: the one way the job's messages name a part of it.

use crate::error::ConfigError;
use std::fmt;

/// A part of a job config that a problem belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Place<'a> {
    /// The `[process]` section.
    Process,
    /// The `[source]`, of this type.
    Source(&'a str),
    /// A module: its label and type.
    Module(&'a str, &'a str),
    /// A path, by name.
    Path(&'a str),
    /// An end path, by name.
    EndPath(&'a str),
    /// The order of the modules as a whole.
    Schedule,
}

impl fmt::Display for Place<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Place::Process => write!(f, "[process]"),
            Place::Source(type_name) => write!(f, "source ({type_name})"),
            Place::Module(label, type_name) => write!(f, "module '{label}' ({type_name})"),
            Place::Path(name) => write!(f, "path '{name}'"),
            Place::EndPath(name) => write!(f, "endpath '{name}'"),
            Place::Schedule => write!(f, "schedule"),
        }
    }
}

impl Place<'_> {
    /// A problem here.
    pub(crate) fn error(&self, message: impl Into<String>) -> ConfigError {
        ConfigError::new(self.to_string(), message)
    }

    /// Each of `messages` as a problem here.
    pub(crate) fn errors(&self, messages: Vec<String>) -> impl Iterator<Item = ConfigError> + '_ {
        messages.into_iter().map(|m| self.error(m))
    }
}
