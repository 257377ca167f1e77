//! One event's model inputs from a data config: each input group as a `[C, len]` buffer.

use crate::config::InputGroup;
use crate::eval::{Column, EvalError, Evaluator};
use std::sync::Arc;

/// How many particles an event's inputs hold.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Length {
    /// The event's own count, truncated to the group length (no padding).
    Real,
    /// Always the group length, padded by the group's `pad_mode` (as weaver trains).
    Fixed,
}

/// Why a batch's inputs could not be built; names the group, variable or column.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum InputError {
    /// A variable could not be evaluated.
    #[error(transparent)]
    Eval(#[from] EvalError),
    /// The groups do not share one particle length.
    #[error(
        "input '{group}' has length {found:?}; every input fed per particle needs the same length ({expected})"
    )]
    Length {
        /// The group.
        group: String,
        /// Its length.
        found: Option<usize>,
        /// The length of the first group.
        expected: usize,
    },
    /// A NaN in a model input.
    #[error(
        "variable '{variable}' of input '{group}' is NaN for particle {particle} of event {row}"
    )]
    NotANumber {
        /// The group.
        group: String,
        /// The variable.
        variable: String,
        /// The event's row in the batch.
        row: usize,
        /// The particle within the event.
        particle: usize,
    },
}

/// The evaluated variables of some input groups for one batch.
#[derive(Debug)]
pub struct BatchInputs<'g> {
    groups: Vec<&'g InputGroup>,
    columns: Vec<Vec<Arc<Column>>>,
    offsets: Vec<usize>,
    length: usize,
}

/// The particle length shared by `groups` (an error names a group that differs).
pub fn common_length(groups: &[&InputGroup]) -> Result<usize, InputError> {
    let expected = groups.first().and_then(|g| g.length).unwrap_or(0);
    match groups
        .iter()
        .find(|g| g.length != Some(expected) || expected == 0)
    {
        Some(g) => Err(InputError::Length {
            group: g.name.clone(),
            found: g.length,
            expected,
        }),
        None => Ok(expected),
    }
}

impl<'g> BatchInputs<'g> {
    /// Evaluates every variable of `groups` (all per particle, of one common length).
    pub fn evaluate(
        evaluator: &mut Evaluator,
        groups: Vec<&'g InputGroup>,
    ) -> Result<Self, InputError> {
        let length = common_length(&groups)?;
        let mut columns = Vec::with_capacity(groups.len());
        for g in &groups {
            let vars = g
                .vars
                .iter()
                .map(|v| evaluator.variable(&v.name))
                .collect::<Result<Vec<_>, _>>()?;
            columns.push(vars);
        }
        let offsets = evaluator
            .offsets()
            .map(<[usize]>::to_vec)
            .unwrap_or_default();
        Ok(BatchInputs {
            groups,
            columns,
            offsets,
            length,
        })
    }

    /// Particles of event `row` in the input (before truncation).
    pub fn particles(&self, row: usize) -> usize {
        match (self.offsets.get(row), self.offsets.get(row + 1)) {
            (Some(a), Some(b)) => b - a,
            _ => 0,
        }
    }

    /// The inputs of event `row`: `(len, buffers)` with one `[C, len]` buffer per group, or
    /// `None` for an event without particles.
    pub fn event(
        &self,
        row: usize,
        mode: Length,
    ) -> Result<Option<(usize, Vec<Vec<f32>>)>, InputError> {
        let n = self.particles(row);
        if n == 0 {
            return Ok(None);
        }
        let len = match mode {
            Length::Real => n.min(self.length),
            Length::Fixed => self.length,
        };
        let start = self.offsets[row];
        let mut buffers = Vec::with_capacity(self.groups.len());
        for (g, columns) in self.groups.iter().zip(&self.columns) {
            let mut buf = vec![0.0f32; g.vars.len() * len];
            for ((var, column), out) in g.vars.iter().zip(columns).zip(buf.chunks_mut(len)) {
                let repeated;
                let x: &[f64] = match column.as_ref() {
                    Column::Particle(v) => &v[start..start + n],
                    Column::Event(v) => {
                        repeated = vec![v[row]; n];
                        &repeated
                    }
                };
                var.fill(x, g.pad_mode, out);
                if let Some(particle) = out.iter().position(|v| v.is_nan()) {
                    return Err(InputError::NotANumber {
                        group: g.name.clone(),
                        variable: var.name.clone(),
                        row,
                        particle,
                    });
                }
            }
            buffers.push(buf);
        }
        Ok(Some((len, buffers)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::DataConfig;
    use arrow::array::{ArrayRef, Float32Array, ListArray};
    use arrow::datatypes::Float32Type;

    const YAML: &str = "new_variables:\n  mask: ak.ones_like(e)\n  le: np.log(e)\n  rel: e / s\ninputs:\n  f:\n    length: 3\n    pad_mode: wrap\n    vars: [[le, 0, 2], [rel, null], [s, null]]\n  m:\n    length: 3\n    pad_mode: constant\n    vars: [[mask, null]]\n";

    fn lookup(name: &str) -> Option<ArrayRef> {
        match name {
            "e" => Some(std::sync::Arc::new(ListArray::from_iter_primitive::<
                Float32Type,
                _,
                _,
            >(vec![
                Some(vec![Some(1.0), Some(4.0)]),
                Some(vec![]),
                Some(vec![Some(2.0), Some(1.0), Some(8.0), Some(4.0)]),
                Some(vec![Some(-1.0)]),
            ]))),
            "s" => Some(std::sync::Arc::new(Float32Array::from(vec![
                5.0, 1.0, 15.0, 1.0,
            ]))),
            _ => None,
        }
    }

    #[test]
    fn events_are_transformed_truncated_and_padded() {
        let c = DataConfig::from_yaml_str(YAML).unwrap();
        let mut ev = Evaluator::new(&c, 4, lookup);
        let b = BatchInputs::evaluate(&mut ev, vec![c.input("f").unwrap(), c.input("m").unwrap()])
            .unwrap();
        let l4 = (4.0f64.ln() * 2.0) as f32;
        let (len, bufs) = b.event(0, Length::Fixed).unwrap().unwrap();
        assert_eq!(len, 3);
        assert_eq!(
            bufs[0],
            vec![0.0, l4, 0.0, 0.2, 0.8, 0.2, 5.0, 5.0, 5.0],
            "wrap repeats particle 0"
        );
        assert_eq!(bufs[1], vec![1.0, 1.0, 0.0], "the mask pads with 0");
        let (len, bufs) = b.event(0, Length::Real).unwrap().unwrap();
        assert_eq!((len, bufs[1].clone()), (2, vec![1.0, 1.0]));
        assert_eq!(
            b.event(1, Length::Fixed).unwrap(),
            None,
            "no particles: no inputs"
        );
        let (len, bufs) = b.event(2, Length::Real).unwrap().unwrap();
        assert_eq!(len, 3, "truncated to the length");
        assert_eq!(
            &bufs[0][3..6],
            &[2.0 / 15.0, 1.0 / 15.0, 8.0 / 15.0],
            "first three in input order"
        );
        let err = b.event(3, Length::Real).unwrap_err().to_string();
        assert_eq!(
            err,
            "variable 'le' of input 'f' is NaN for particle 0 of event 3"
        );
    }

    #[test]
    fn groups_must_share_a_length() {
        let c = DataConfig::from_yaml_str(
            "inputs:\n  a:\n    length: 3\n    vars: [x]\n  b:\n    length: 4\n    vars: [x]\n",
        )
        .unwrap();
        let err = common_length(&[c.input("a").unwrap(), c.input("b").unwrap()]).unwrap_err();
        assert!(
            err.to_string().starts_with("input 'b' has length Some(4)"),
            "{err}"
        );
    }
}
