//! The physics processes the toy can generate.

use std::fmt;
use std::str::FromStr;

use crate::ToyError;

/// A generated process; its name is the `process` column, its index the `process_index` column.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Process {
    /// SM-like gluon-fusion HH -> b bbar b bbar (m_h1 = m_h2 = 125 GeV).
    Hh4b,
    /// Variable-mass h3 -> h1 h2 -> 4b, the paper's 136-class training signal.
    H1h2,
    /// ZZ -> b bbar b bbar, the paper's calibration process.
    Zz4b,
    /// ZH -> b bbar b bbar, the paper's intermediate validation process.
    Zh4b,
    /// QCD multijet: 2 -> 2 scatter plus extra radiation.
    Qcd,
    /// All-hadronic ttbar: t -> b W, W -> q qbar'.
    Ttbar,
}

impl Process {
    /// Every process, in `process_index` order.
    pub fn all() -> [Process; 6] {
        use Process::*;
        [Qcd, Ttbar, Hh4b, H1h2, Zz4b, Zh4b]
    }

    /// The `process_index` column: 0 = QCD, 1 = ttbar (the paper's two background classes),
    /// signals from 2 upwards.
    pub fn index(&self) -> i32 {
        match self {
            Process::Qcd => 0,
            Process::Ttbar => 1,
            Process::Hh4b => 2,
            Process::H1h2 => 3,
            Process::Zz4b => 4,
            Process::Zh4b => 5,
        }
    }

    /// The name used on the command line and in the `process` column.
    pub fn name(&self) -> &'static str {
        match self {
            Process::Hh4b => "hh4b",
            Process::H1h2 => "h1h2",
            Process::Zz4b => "zz4b",
            Process::Zh4b => "zh4b",
            Process::Qcd => "qcd",
            Process::Ttbar => "ttbar",
        }
    }

    /// True for the boson-pair processes, whose two bosons fill the `gen_higgs*` columns.
    pub fn has_boson_pair(&self) -> bool {
        !matches!(self, Process::Qcd | Process::Ttbar)
    }
}

impl fmt::Display for Process {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Process {
    type Err = ToyError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Process::all()
            .into_iter()
            .find(|p| p.name() == s)
            .ok_or_else(|| ToyError::UnknownProcess {
                name: s.to_string(),
                known: Process::all().map(|p| p.name()).join(", "),
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_indices_are_distinct() {
        let mut seen = std::collections::HashSet::new();
        for p in Process::all() {
            assert_eq!(p.name().parse::<Process>().ok(), Some(p));
            assert_eq!(p.to_string(), p.name());
            assert!(seen.insert(p.index()));
        }
        assert_eq!(Process::Qcd.index(), 0);
        assert_eq!(Process::Ttbar.index(), 1);
    }

    #[test]
    fn unknown_name_lists_the_known_ones() {
        let err = "hh5b".parse::<Process>().err().map(|e| e.to_string());
        assert!(err.is_some_and(|e| e.contains("hh5b") && e.contains("zz4b")));
    }
}
