//! Weighted histograms split by process: the accumulator every histogram sink fills and
//! merges in input order.

use super::axis::Axis;
use serde::{Deserialize, Serialize};
use serde_json::{Value, json};
use std::collections::BTreeMap;

/// The contents of one histogram (its axes are the sink's): Σw and Σw² per cell, row-major
/// with the first axis outermost.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Hist {
    /// Σw per cell.
    pub values: Vec<f64>,
    /// Σw² per cell (the variance of the value).
    pub variances: Vec<f64>,
    /// Events filled (inside or outside the axes).
    pub entries: u64,
    /// Σw of what fell outside the axes.
    pub outside: f64,
}

impl Hist {
    /// An empty histogram of `cells` cells.
    pub fn new(cells: usize) -> Self {
        Hist {
            values: vec![0.0; cells],
            variances: vec![0.0; cells],
            entries: 0,
            outside: 0.0,
        }
    }

    /// Adds `w` to a cell, with its own variance contribution `w2` (not always w²: a share
    /// of one event split over several cells is correlated).
    pub fn add(&mut self, cell: usize, w: f64, w2: f64) {
        self.values[cell] += w;
        self.variances[cell] += w2;
    }

    /// Adds another histogram of the same shape (later events).
    pub fn merge(&mut self, other: &Hist) {
        let add = |a: &mut [f64], b: &[f64]| a.iter_mut().zip(b).for_each(|(x, y)| *x += y);
        add(&mut self.values, &other.values);
        add(&mut self.variances, &other.variances);
        self.entries += other.entries;
        self.outside += other.outside;
    }

    /// Σw inside the axes.
    pub fn sum(&self) -> f64 {
        self.values.iter().sum()
    }
}

/// One histogram per process label, in name order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProcessHists {
    cells: usize,
    /// The histograms by process.
    pub by_process: BTreeMap<String, Hist>,
}

impl ProcessHists {
    /// No processes yet; each histogram will have `cells` cells.
    pub fn new(cells: usize) -> Self {
        ProcessHists {
            cells,
            by_process: BTreeMap::new(),
        }
    }

    /// The histogram of `process`, created empty on first use.
    pub fn get(&mut self, process: &str) -> &mut Hist {
        if !self.by_process.contains_key(process) {
            self.by_process
                .insert(process.to_string(), Hist::new(self.cells));
        }
        // Just inserted if it was missing.
        self.by_process
            .get_mut(process)
            .expect("histogram of the process exists")
    }

    /// Adds another accumulator (later events).
    pub fn merge(&mut self, other: ProcessHists) {
        for (process, hist) in other.by_process {
            match self.by_process.get_mut(&process) {
                Some(h) => h.merge(&hist),
                None => {
                    self.by_process.insert(process, hist);
                }
            }
        }
    }

    /// The JSON form: axes (title, edges) and per process values, variances, entries, Σw
    /// outside; 2D values are nested, `values[i][j]` for bin i of the first axis.
    pub fn to_json(&self, axes: &[&Axis]) -> Value {
        let shape = |v: &[f64]| -> Value {
            match axes {
                [_, y] => v.chunks(y.bins()).map(|row| json!(row)).collect(),
                _ => json!(v),
            }
        };
        let processes: serde_json::Map<String, Value> = self
            .by_process
            .iter()
            .map(|(name, h)| {
                let value = json!({
                    "values": shape(&h.values),
                    "variances": shape(&h.variances),
                    "entries": h.entries,
                    "sum_weights": h.sum(),
                    "outside": h.outside,
                });
                (name.clone(), value)
            })
            .collect();
        json!({ "axes": axes, "processes": processes })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn merging_adds_cells_and_keeps_processes_sorted() {
        let mut a = ProcessHists::new(2);
        a.get("qcd").add(0, 1.0, 1.0);
        let mut b = ProcessHists::new(2);
        b.get("hh4b").add(1, 2.0, 4.0);
        b.get("qcd").add(0, 0.5, 0.25);
        a.merge(b);
        assert_eq!(a.by_process.keys().collect::<Vec<_>>(), ["hh4b", "qcd"]);
        assert_eq!(a.by_process["qcd"].values, [1.5, 0.0]);
        assert_eq!(a.by_process["qcd"].variances, [1.25, 0.0]);
        let x = Axis::uniform("x", 1, 0.0, 1.0).unwrap();
        let y = Axis::uniform("y", 2, 0.0, 1.0).unwrap();
        let v = a.to_json(&[&x, &y]);
        assert_eq!(v["processes"]["hh4b"]["values"], json!([[0.0, 2.0]]));
        assert_eq!(v["axes"][1]["edges"], json!([0.0, 0.5, 1.0]));
    }
}
