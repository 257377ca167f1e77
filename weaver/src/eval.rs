//! Evaluates `new_variables` over a batch of Arrow columns, one row per event.
//!
//! Values are per event (numeric scalar columns) or per particle (`List<numeric>` columns);
//! every list column of one evaluation shares one particle axis (the same multiplicity per
//! event), and per-event values broadcast onto it. Booleans are 0/1. Arithmetic is in f64.

use crate::config::DataConfig;
use crate::expr::{BinaryOp, Expr, Func, UnaryOp};
use arrow::array::{Array, ArrayRef, AsArray, ListArray};
use arrow::compute::cast;
use arrow::datatypes::{DataType, Float64Type};
use std::collections::HashMap;
use std::sync::Arc;

/// A variable's values for every event of the batch.
#[derive(Debug, Clone, PartialEq)]
pub enum Column {
    /// One value per event.
    Event(Vec<f64>),
    /// One value per particle, on the evaluation's particle axis (see [`Evaluator::offsets`]).
    Particle(Vec<f64>),
}

/// Why a variable could not be evaluated; names the variable or column.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum EvalError {
    /// A name that is neither a new variable nor a column of the batch.
    #[error(
        "variable '{0}' is neither a new_variable of the data config nor a column of the input"
    )]
    Unknown(String),
    /// A column of a type the evaluator does not read.
    #[error("column '{name}' is {found}; expected a numeric or boolean scalar or a list of them")]
    WrongType {
        /// Column name.
        name: String,
        /// Its Arrow type.
        found: String,
    },
    /// Nulls where a value is needed.
    #[error("column '{0}' holds nulls")]
    Nulls(String),
    /// A new variable that depends on itself.
    #[error("new_variable '{0}' depends on itself")]
    Cycle(String),
    /// A list column whose multiplicities differ from the other list columns.
    #[error(
        "column '{name}' has {found} entries in event {row}, other particle columns {expected}"
    )]
    Mismatch {
        /// Column name.
        name: String,
        /// Row of the first differing event.
        row: usize,
        /// Its multiplicity there.
        found: usize,
        /// The multiplicity of the particle axis.
        expected: usize,
    },
}

/// Evaluates the variables of a data config on one batch, each at most once.
pub struct Evaluator<'a> {
    config: &'a DataConfig,
    rows: usize,
    lookup: Box<dyn Fn(&str) -> Option<ArrayRef> + 'a>,
    offsets: Option<Vec<usize>>,
    cache: HashMap<String, Arc<Column>>,
    /// New variables being evaluated, innermost last.
    evaluating: Vec<String>,
}

impl<'a> Evaluator<'a> {
    /// An evaluator for a batch of `rows` events whose columns `lookup` returns by name.
    pub fn new(
        config: &'a DataConfig,
        rows: usize,
        lookup: impl Fn(&str) -> Option<ArrayRef> + 'a,
    ) -> Self {
        Evaluator {
            config,
            rows,
            lookup: Box::new(lookup),
            offsets: None,
            cache: HashMap::new(),
            evaluating: Vec::new(),
        }
    }

    /// The particle axis, `rows + 1` offsets, once a list column has been read.
    pub fn offsets(&self) -> Option<&[usize]> {
        self.offsets.as_deref()
    }

    /// Particles of event `row` (0 before any list column was read).
    pub fn count(&self, row: usize) -> usize {
        self.offsets.as_ref().map_or(0, |o| o[row + 1] - o[row])
    }

    /// The values of `name`: a new variable (evaluated from its expression, never from an input
    /// column of the same name) or an input column.
    pub fn variable(&mut self, name: &str) -> Result<Arc<Column>, EvalError> {
        if let Some(c) = self.cache.get(name) {
            return Ok(c.clone());
        }
        let column = match self.config.new_variable(name) {
            // A config read from YAML was checked for cycles; one built in code may have one.
            Some(_) if self.evaluating.iter().any(|n| n == name) => {
                return Err(EvalError::Cycle(name.to_string()));
            }
            Some(expr) => {
                self.evaluating.push(name.to_string());
                let column = self.eval(expr);
                self.evaluating.pop();
                column?
            }
            None => self.read(name)?,
        };
        let column = Arc::new(column);
        self.cache.insert(name.to_string(), column.clone());
        Ok(column)
    }

    /// Reads an input column as f64 values.
    fn read(&mut self, name: &str) -> Result<Column, EvalError> {
        let array = (self.lookup)(name).ok_or_else(|| EvalError::Unknown(name.to_string()))?;
        let wrong = || EvalError::WrongType {
            name: name.to_string(),
            found: array.data_type().to_string(),
        };
        match array.data_type() {
            DataType::List(item) if numeric(item.data_type()) => {
                let list: &ListArray = array.as_list();
                if list.null_count() > 0 || list.values().null_count() > 0 {
                    return Err(EvalError::Nulls(name.to_string()));
                }
                let offsets: Vec<usize> =
                    list.value_offsets().iter().map(|&o| o as usize).collect();
                self.check_axis(name, offsets)?;
                let (start, end) = (
                    list.value_offsets()[0] as usize,
                    list.value_offsets()[self.rows] as usize,
                );
                let values = list.values().slice(start, end - start);
                Ok(Column::Particle(to_f64(&values).ok_or_else(wrong)?))
            }
            dt if numeric(dt) => {
                if array.null_count() > 0 {
                    return Err(EvalError::Nulls(name.to_string()));
                }
                Ok(Column::Event(to_f64(&array).ok_or_else(wrong)?))
            }
            _ => Err(wrong()),
        }
    }

    /// Makes `offsets` (rebased to start at 0) the particle axis or checks it against it.
    fn check_axis(&mut self, name: &str, offsets: Vec<usize>) -> Result<(), EvalError> {
        let base = offsets.first().copied().unwrap_or(0);
        let offsets: Vec<usize> = offsets.iter().map(|o| o - base).collect();
        match &self.offsets {
            None => {
                self.offsets = Some(offsets);
                Ok(())
            }
            Some(axis) if *axis == offsets => Ok(()),
            Some(axis) => {
                let row = (0..self.rows)
                    .find(|&r| axis[r + 1] - axis[r] != offsets[r + 1] - offsets[r])
                    .unwrap_or(0);
                Err(EvalError::Mismatch {
                    name: name.to_string(),
                    row,
                    found: offsets[row + 1] - offsets[row],
                    expected: axis[row + 1] - axis[row],
                })
            }
        }
    }

    fn eval(&mut self, expr: &Expr) -> Result<Column, EvalError> {
        Ok(match expr {
            Expr::Number(v) => Column::Event(vec![*v; self.rows]),
            Expr::Var(name) => (*self.variable(name)?).clone(),
            Expr::Unary(op, e) => {
                let f: fn(f64) -> f64 = match op {
                    UnaryOp::Neg => |x| -x,
                    UnaryOp::Not => |x| truth(x == 0.0),
                };
                map1(self.eval(e)?, f)
            }
            Expr::Binary(op, a, b) => {
                let (a, b) = (self.eval(a)?, self.eval(b)?);
                map2(a, b, self.offsets(), binary(*op))
            }
            Expr::Call(func, args) => {
                let mut values = Vec::with_capacity(args.len());
                for a in args {
                    values.push(self.eval(a)?);
                }
                self.call(*func, values)
            }
        })
    }

    fn call(&self, func: Func, mut args: Vec<Column>) -> Column {
        let first = args.remove(0);
        let offsets = self.offsets();
        match func {
            Func::Log => map1(first, f64::ln),
            Func::Exp => map1(first, f64::exp),
            Func::Tanh => map1(first, f64::tanh),
            Func::Abs => map1(first, f64::abs),
            Func::Sqrt => map1(first, f64::sqrt),
            Func::OnesLike => map1(first, |_| 1.0),
            Func::ZerosLike => map1(first, |_| 0.0),
            Func::Hypot => map2(first, args.remove(0), offsets, f64::hypot),
            Func::Clip | Func::Where => {
                args.insert(0, first);
                let (particle, v) = align(args, offsets);
                let f: fn(f64, f64, f64) -> f64 = match func {
                    Func::Clip => |x, lo, hi| x.max(lo).min(hi),
                    _ => |c, a, b| if c != 0.0 { a } else { b },
                };
                let values = (0..v[0].len()).map(|i| f(v[0][i], v[1][i], v[2][i]));
                wrap(particle, values.collect())
            }
        }
    }
}

fn numeric(dt: &DataType) -> bool {
    dt.is_numeric() || *dt == DataType::Boolean
}

fn to_f64(array: &ArrayRef) -> Option<Vec<f64>> {
    let values = cast(array, &DataType::Float64).ok()?;
    Some(values.as_primitive::<Float64Type>().values().to_vec())
}

fn truth(b: bool) -> f64 {
    if b { 1.0 } else { 0.0 }
}

fn binary(op: BinaryOp) -> fn(f64, f64) -> f64 {
    match op {
        BinaryOp::Add => |a, b| a + b,
        BinaryOp::Sub => |a, b| a - b,
        BinaryOp::Mul => |a, b| a * b,
        BinaryOp::Div => |a, b| a / b,
        BinaryOp::Pow => f64::powf,
        BinaryOp::Eq => |a, b| truth(a == b),
        BinaryOp::Ne => |a, b| truth(a != b),
        BinaryOp::Lt => |a, b| truth(a < b),
        BinaryOp::Le => |a, b| truth(a <= b),
        BinaryOp::Gt => |a, b| truth(a > b),
        BinaryOp::Ge => |a, b| truth(a >= b),
        BinaryOp::And => |a, b| truth(a != 0.0 && b != 0.0),
        BinaryOp::Or => |a, b| truth(a != 0.0 || b != 0.0),
    }
}

fn map1(c: Column, f: impl Fn(f64) -> f64) -> Column {
    match c {
        Column::Event(v) => Column::Event(v.into_iter().map(f).collect()),
        Column::Particle(v) => Column::Particle(v.into_iter().map(f).collect()),
    }
}

/// Applies `f` element-wise, broadcasting per-event values onto the particle axis.
fn map2(a: Column, b: Column, offsets: Option<&[usize]>, f: impl Fn(f64, f64) -> f64) -> Column {
    let (particle, v) = align(vec![a, b], offsets);
    wrap(
        particle,
        v[0].iter().zip(&v[1]).map(|(&x, &y)| f(x, y)).collect(),
    )
}

/// The values of `columns` on one common axis: the particle axis if any of them is per
/// particle (per-event values broadcast onto it), else the event axis.
fn align(columns: Vec<Column>, offsets: Option<&[usize]>) -> (bool, Vec<Vec<f64>>) {
    let particle = columns.iter().any(|c| matches!(c, Column::Particle(_)));
    let values = columns
        .into_iter()
        .map(|c| match c {
            Column::Event(v) if particle => broadcast(&v, offsets).collect(),
            Column::Event(v) | Column::Particle(v) => v,
        })
        .collect();
    (particle, values)
}

fn wrap(particle: bool, values: Vec<f64>) -> Column {
    if particle {
        Column::Particle(values)
    } else {
        Column::Event(values)
    }
}

/// Per-event values repeated for each particle of the event.
fn broadcast<'v>(
    values: &'v [f64],
    offsets: Option<&'v [usize]>,
) -> impl Iterator<Item = f64> + 'v {
    let offsets = offsets.unwrap_or(&[]);
    offsets
        .windows(2)
        .zip(values)
        .flat_map(|(w, &v)| std::iter::repeat_n(v, w[1] - w[0]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use arrow::array::{Float32Array, Int32Array, ListArray};
    use arrow::datatypes::{Float32Type, Int32Type};

    fn config(vars: &str) -> DataConfig {
        DataConfig::from_yaml_str(&format!("new_variables:\n{vars}\ninputs: {{}}\n")).unwrap()
    }

    fn lookup(name: &str) -> Option<ArrayRef> {
        let list_f = |v: Vec<Option<Vec<Option<f32>>>>| {
            Arc::new(ListArray::from_iter_primitive::<Float32Type, _, _>(v)) as ArrayRef
        };
        match name {
            "px" => Some(list_f(vec![
                Some(vec![Some(3.0), Some(0.0)]),
                Some(vec![Some(1.0)]),
            ])),
            "py" => Some(list_f(vec![
                Some(vec![Some(4.0), Some(2.0)]),
                Some(vec![Some(0.0)]),
            ])),
            "pid" => Some(Arc::new(ListArray::from_iter_primitive::<Int32Type, _, _>(
                vec![Some(vec![Some(11), Some(22)]), Some(vec![Some(-13)])],
            ))),
            "short" => Some(list_f(vec![Some(vec![Some(1.0)]), Some(vec![Some(1.0)])])),
            "sum_pt" => Some(Arc::new(Float32Array::from(vec![10.0, 2.0]))),
            "n" => Some(Arc::new(Int32Array::from(vec![2, 1]))),
            _ => None,
        }
    }

    fn eval(cfg: &DataConfig, name: &str) -> Result<Column, EvalError> {
        let mut e = Evaluator::new(cfg, 2, lookup);
        e.variable(name).map(|c| (*c).clone())
    }

    #[test]
    fn arithmetic_functions_and_broadcasting() {
        let cfg = config(
            "  pt: np.hypot(px, py)\n  rel: np.log(pt / sum_pt)\n  twice: 2 * n - 1\n  sq: px ** 2 + -1\n  cl: np.clip(px, 0.5, 2)\n  w: ak.where(px > 0.5, px, -py)",
        );
        assert_eq!(
            eval(&cfg, "pt").unwrap(),
            Column::Particle(vec![5.0, 2.0, 1.0])
        );
        assert_eq!(
            eval(&cfg, "rel").unwrap(),
            Column::Particle(vec![(0.5f64).ln(), (0.2f64).ln(), (0.5f64).ln()])
        );
        assert_eq!(eval(&cfg, "twice").unwrap(), Column::Event(vec![3.0, 1.0]));
        assert_eq!(
            eval(&cfg, "sq").unwrap(),
            Column::Particle(vec![8.0, -1.0, 0.0])
        );
        assert_eq!(
            eval(&cfg, "cl").unwrap(),
            Column::Particle(vec![2.0, 0.5, 1.0])
        );
        assert_eq!(
            eval(&cfg, "w").unwrap(),
            Column::Particle(vec![3.0, -2.0, 1.0])
        );
    }

    #[test]
    fn logic_on_integer_lists() {
        let cfg = config(
            "  is_e: (pid == 11) | (pid == -11)\n  is_mu: (pid == 13) | (pid == -13)\n  other: ~is_e & ~is_mu\n  mask: ak.ones_like(px)\n  zero: ak.zeros_like(px)",
        );
        assert_eq!(
            eval(&cfg, "is_e").unwrap(),
            Column::Particle(vec![1.0, 0.0, 0.0])
        );
        assert_eq!(
            eval(&cfg, "is_mu").unwrap(),
            Column::Particle(vec![0.0, 0.0, 1.0])
        );
        assert_eq!(
            eval(&cfg, "other").unwrap(),
            Column::Particle(vec![0.0, 1.0, 0.0])
        );
        assert_eq!(eval(&cfg, "mask").unwrap(), Column::Particle(vec![1.0; 3]));
        assert_eq!(eval(&cfg, "zero").unwrap(), Column::Particle(vec![0.0; 3]));
    }

    #[test]
    fn errors_name_the_variable_or_column() {
        let cfg = config("  bad: missing + 1\n  mix: px + short");
        assert_eq!(
            eval(&cfg, "bad").unwrap_err(),
            EvalError::Unknown("missing".into())
        );
        let e = eval(&cfg, "mix").unwrap_err();
        assert_eq!(
            e.to_string(),
            "column 'short' has 1 entries in event 0, other particle columns 2"
        );
    }

    #[test]
    fn a_cycle_in_a_config_built_in_code_is_an_error() {
        // Found by fuzz/fuzz_targets/expression.rs: a variable defined through itself recursed
        // until the stack ran out.
        let cfg = DataConfig {
            selection: None,
            new_variables: vec![
                ("a".into(), crate::expr::parse("b + 1").unwrap()),
                ("b".into(), crate::expr::parse("np.abs(a)").unwrap()),
            ],
            inputs: Vec::new(),
            labels: crate::config::Labels::None,
            observers: Vec::new(),
        };
        assert_eq!(eval(&cfg, "a").unwrap_err(), EvalError::Cycle("a".into()));
    }
}
