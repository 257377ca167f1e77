//! Sums, differences and products of two f32 tensors, one broadcast to the other's shape,
//! row by row along the last axis.
//!
//! Why: tract lowers a binary operator to its vector loops only when it can prove the loop
//! long enough (32 elements), and a shape with the model's symbolic batch and particle
//! counts proves nothing. So every residual connection of a ParT block (`x + residual`,
//! `[N, P, C]` on both sides) and the key mask added to the pair bias (`[N, H, P, P]` plus
//! `[N, 1, 1, P]`) ran through ndarray's generic broadcasting loop: 0.05 ms per residual sum
//! of SophonAK4's 32 768 values, twenty per batch, and 0.4–0.6 ms for the mask
//! (BENCHMARKS.md). Here the output is walked a row of its last axis at a time, the other
//! input giving a whole row or one value, and the compiler vectorises the rows.
//!
//! The pass replaces every f32 `Add`, `Sub` and `Mul` of two non-constant inputs of one rank
//! whose output has the shape of one of them; the result is written into that one, in place
//! where nothing else reads it. It is bit-identical to tract's: one IEEE operation per
//! element.

use super::rewrite::rewrite_all;
use hh4b_simd::Kernel;
use tract_onnx::prelude::*;
use tract_onnx::tract_core::internal::*;
use tract_onnx::tract_core::ops::binary::TypedBinOp;
use tract_onnx::tract_core::ops::math::{Add, Mul, Sub};

/// The operation of an [`ElementwiseBinary`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Arithmetic {
    /// `a + b`.
    Add,
    /// `a - b`.
    Sub,
    /// `a · b`.
    Mul,
}

/// `a ∘ b` element by element for two f32 tensors of one rank, one of them broadcast to the
/// other's shape (each of its axes the other's or 1).
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct ElementwiseBinary {
    /// Which operation.
    pub op: Arithmetic,
}

impl Op for ElementwiseBinary {
    fn name(&self) -> StaticName {
        "ElementwiseBinary".into()
    }

    fn info(&self) -> TractResult<Vec<String>> {
        Ok(vec![format!("{:?}", self.op)])
    }

    op_as_typed_op!();
}

/// The input that broadcasts, as the rows of the output see it: for each axis but the last,
/// its stride (0 where it has size 1), and whether its last axis is a whole row or one value.
struct RowSource<'a> {
    data: &'a [f32],
    strides: TVec<usize>,
    whole_rows: bool,
}

impl<'a> RowSource<'a> {
    fn new(data: &'a [f32], shape: &[usize], out: &[usize]) -> Self {
        let natural = Tensor::natural_strides(shape);
        let rank = out.len();
        let strides = (0..rank - 1)
            .map(|k| {
                if shape[k] == 1 {
                    0
                } else {
                    natural[k] as usize
                }
            })
            .collect();
        RowSource {
            data,
            strides,
            whole_rows: shape[rank - 1] == out[rank - 1],
        }
    }
}

impl EvalOp for ElementwiseBinary {
    op_out_of_plan!();

    fn eval(&self, _ctx: &EvalContext, inputs: TVec<TValue>) -> TractResult<TVec<TValue>> {
        let (a, b) = args_2!(inputs);
        let fits = |small: &[usize], big: &[usize]| {
            !big.is_empty()
                && small.len() == big.len()
                && small.iter().zip(big).all(|(&d, &o)| d == o || d == 1)
        };
        // The result goes into the input of the output's shape, in place where tract holds
        // it only here (as its own binary operators do): a fresh tensor per operator cost
        // the paper-size ParT 7 % in allocations.
        let (big, small, small_on_left) = if fits(b.shape(), a.shape()) {
            (a, b, false)
        } else if fits(a.shape(), b.shape()) {
            (b, a, true)
        } else {
            bail!(
                "ElementwiseBinary: shapes {:?} and {:?} do not broadcast to one of them",
                a.shape(),
                b.shape()
            );
        };
        let shape: TVec<usize> = big.shape().into();
        let mut output = big.into_tensor();
        let mut plain_out = output.try_as_plain_ram_mut()?;
        let out = plain_out.as_slice_mut::<f32>()?;
        let plain_small = small.try_as_plain_ram()?;
        let other = &RowSource::new(plain_small.as_slice::<f32>()?, small.shape(), &shape);
        let shape = &shape[..];
        // `f(x, y)` with `x` from the left input, whichever is updated in place.
        macro_rules! rows {
            ($op:tt) => {
                if small_on_left {
                    hh4b_simd::run(Rows { f: |o: f32, x: f32| x $op o, out, shape, other })
                } else {
                    hh4b_simd::run(Rows { f: |o: f32, y: f32| o $op y, out, shape, other })
                }
            };
        }
        match self.op {
            Arithmetic::Add => rows!(+),
            Arithmetic::Sub => rows!(-),
            Arithmetic::Mul => rows!(*),
        }
        drop(plain_out);
        Ok(tvec!(output.into_tvalue()))
    }
}

/// `out` ← `f(out, other)`, a row of the last axis at a time, as a [`Kernel`] compiled for
/// the CPU's widest vectors (the same bits on each). The offset of `other`'s row moves like
/// an odometer over the other axes.
struct Rows<'a, F> {
    f: F,
    out: &'a mut [f32],
    shape: &'a [usize],
    other: &'a RowSource<'a>,
}

impl<F: Fn(f32, f32) -> f32> Kernel for Rows<'_, F> {
    type Output = ();

    #[inline(always)]
    fn run(self) {
        let Rows {
            f,
            out,
            shape,
            other,
        } = self;
        let width = shape[shape.len() - 1];
        if width == 0 {
            return;
        }
        let outer = &shape[..shape.len() - 1];
        let mut index: TVec<usize> = tvec![0; outer.len()];
        let mut at = 0usize;
        for row in out.chunks_exact_mut(width) {
            if other.whole_rows {
                let values = &other.data[at..at + width];
                row.iter_mut().zip(values).for_each(|(o, &v)| *o = f(*o, v));
            } else {
                let value = other.data[at];
                row.iter_mut().for_each(|o| *o = f(*o, value));
            }
            // The next row: the last outer axis not at its end steps on, the ones after it
            // go back to 0.
            for k in (0..outer.len()).rev() {
                index[k] += 1;
                at += other.strides[k];
                if index[k] < outer[k] {
                    break;
                }
                at -= other.strides[k] * outer[k];
                index[k] = 0;
            }
        }
    }
}

impl TypedOp for ElementwiseBinary {
    as_op!();

    fn output_facts(&self, inputs: &[&TypedFact]) -> TractResult<TVec<TypedFact>> {
        let shape = inputs[0]
            .shape
            .iter()
            .zip(inputs[1].shape.iter())
            .map(|(a, b)| if a.is_one() { b.clone() } else { a.clone() })
            .collect::<TVec<_>>();
        Ok(tvec!(f32::fact(shape)))
    }
}

/// Replaces every f32 `Add`, `Sub` and `Mul` of `model` that [`ElementwiseBinary`] can run
/// by it; returns how many it replaced.
pub fn use_elementwise_binaries(model: &mut TypedModel) -> TractResult<usize> {
    rewrite_all(model, elementwise_binary, |model, id, op| {
        let node = model.node(id);
        let mut patch = TypedModelPatch::new("elementwise_binary");
        let taps = patch.taps(model, &node.inputs)?;
        let out = patch.wire_node(format!("{}.elementwise", node.name), op, &taps)?;
        patch.shunt_outside(model, id.into(), out[0])?;
        Ok(patch)
    })
}

/// If node `id` is a binary operator [`use_elementwise_binaries`] replaces, its replacement.
fn elementwise_binary(model: &TypedModel, id: usize) -> TractResult<Option<ElementwiseBinary>> {
    let node = model.node(id);
    let Some(TypedBinOp(mini, None)) = node.op_as::<TypedBinOp>() else {
        return Ok(None);
    };
    let op = if mini.is::<Add>() {
        Arithmetic::Add
    } else if mini.is::<Sub>() {
        Arithmetic::Sub
    } else if mini.is::<Mul>() {
        Arithmetic::Mul
    } else {
        return Ok(None);
    };
    let [a, b] = node.inputs[..] else {
        return Ok(None);
    };
    let (a, b, out) = (
        model.outlet_fact(a)?,
        model.outlet_fact(b)?,
        model.outlet_fact(id.into())?,
    );
    let f32_only = [a, b, out]
        .iter()
        .all(|f| f.datum_type == f32::datum_type());
    // Constants stay with tract, which folds them into the operators it compiles.
    let variable = a.konst.is_none() && b.konst.is_none();
    // The output has the shape of `a` or of `b`, each axis of the other the same or 1: the
    // shapes the operator's own check accepts, known here symbol for symbol.
    let broadcasts_into = |small: &TypedFact, big: &TypedFact| {
        big.shape == out.shape
            && small.rank() == big.rank()
            && big.rank() > 0
            && small
                .shape
                .iter()
                .zip(big.shape.iter())
                .all(|(d, o)| d == o || d.is_one())
    };
    let broadcast = broadcasts_into(b, a) || broadcasts_into(a, b);
    Ok((f32_only && variable && broadcast).then_some(ElementwiseBinary { op }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_models::{run, tiny_part, tiny_part_inputs, values};
    use tract_onnx::tract_core::ops::math::{add, mul, sub};

    /// `a ∘ b` for sources of `shapes` (the first axis symbolic where `symbolic`), plain and
    /// rewritten, on inputs of the concrete shapes.
    fn compare(op: TypedBinOp, shapes: [&[usize]; 2], symbolic: bool) {
        let scope = SymbolScope::default();
        let n = TDim::from(scope.sym("N"));
        let fact = |shape: &[usize]| {
            let dims: TVec<TDim> = shape
                .iter()
                .enumerate()
                .map(|(k, &d)| {
                    if k == 0 && symbolic && d > 1 {
                        n.clone()
                    } else {
                        d.to_dim()
                    }
                })
                .collect();
            f32::fact(dims)
        };
        let mut model = TypedModel::default();
        let a = model.add_source("a", fact(shapes[0])).unwrap();
        let b = model.add_source("b", fact(shapes[1])).unwrap();
        let name = op.name();
        let out = model.wire_node("op", op, &[a, b]).unwrap();
        model.select_output_outlets(&out).unwrap();
        let mut replaced = model.clone();
        assert_eq!(
            use_elementwise_binaries(&mut replaced).unwrap(),
            1,
            "{name} {shapes:?}"
        );
        let inputs: TVec<TValue> = shapes
            .iter()
            .enumerate()
            .map(|(k, shape)| {
                let data = values(shape.iter().product(), 1 + k as u64);
                Tensor::from_shape(shape, &data).unwrap().into_tvalue()
            })
            .collect();
        assert_eq!(
            run(replaced, &inputs),
            run(model, &inputs),
            "{name} {shapes:?}"
        );
    }

    #[test]
    fn broadcast_sums_differences_and_products_have_tracts_bits() {
        let cases: [[&[usize]; 2]; 5] = [
            // A residual connection, a key mask over heads and queries, a per-channel shift,
            // the mask on the left, a scalar on the left.
            [&[2, 3, 5], &[2, 3, 5]],
            [&[2, 4, 3, 5], &[2, 1, 1, 5]],
            [&[2, 4, 6], &[1, 4, 1]],
            [&[2, 1, 1, 5], &[2, 4, 3, 5]],
            [&[1, 1], &[3, 7]],
        ];
        for shapes in cases {
            for symbolic in [false, true] {
                compare(add(), shapes, symbolic);
                compare(sub(), shapes, symbolic);
                compare(mul(), shapes, symbolic);
            }
        }
    }

    #[test]
    fn rows_get_the_same_bits_on_every_instruction_set() {
        let (a, b) = (values(2 * 3 * 19, 5), values(2 * 19, 6));
        let shape = [2, 3, 19];
        let other = RowSource::new(&b, &[2, 1, 19], &shape);
        let differences = |isa| {
            let mut out = a.clone();
            let rows = Rows {
                f: |x: f32, y: f32| x - y,
                out: &mut out,
                shape: &shape,
                other: &other,
            };
            hh4b_simd::run_on(isa, rows);
            out
        };
        let baseline = hh4b_simd::same_on_every_isa(differences);
        assert_eq!(baseline[3 * 19 + 4], a[3 * 19 + 4] - b[19 + 4]);
    }

    #[test]
    fn constants_and_two_way_broadcasts_are_left_to_tract() {
        let mut model = TypedModel::default();
        let a = model.add_source("a", f32::fact([2, 3])).unwrap();
        let konst = model
            .add_const("c", Tensor::from_shape(&[2, 3], &values(6, 3)).unwrap())
            .unwrap();
        let column = model.add_source("column", f32::fact([2, 1])).unwrap();
        let row = model.add_source("row", f32::fact([1, 3])).unwrap();
        let constant = model.wire_node("constant", mul(), &[a, konst]).unwrap();
        let outer = model.wire_node("outer", add(), &[column, row]).unwrap();
        model
            .select_output_outlets(&[constant[0], outer[0]])
            .unwrap();
        assert_eq!(use_elementwise_binaries(&mut model).unwrap(), 0);
    }

    #[test]
    fn the_tiny_parts_sums_and_products_are_replaced_and_match_tract() {
        let plain = tiny_part();
        let mut replaced = plain.clone();
        let count = use_elementwise_binaries(&mut replaced).unwrap();
        assert!(count >= 4, "{count} replaced");
        let inputs = tiny_part_inputs(3, 29);
        assert_eq!(run(replaced, &inputs), run(plain, &inputs));
    }
}
