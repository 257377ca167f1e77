//! The committed tiny ParT as tract's decluttered graph, with reproducible inputs, for the
//! unit tests of the loader's graph passes (each pass is checked against tract's own
//! evaluation of the same graph).

use crate::fold_static_ifs;
use tract_onnx::prelude::*;

/// `tests/fixtures/part/part_tiny.onnx`, its `If` folded, decluttered by tract.
pub fn tiny_part() -> TypedModel {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/part/part_tiny.onnx"
    );
    let onnx = tract_onnx::onnx();
    let bytes = std::fs::read(path).unwrap();
    let mut proto = onnx.proto_model_for_read(&mut bytes.as_slice()).unwrap();
    fold_static_ifs(&mut proto).unwrap();
    onnx.model_for_proto_model(&proto)
        .and_then(|m| m.into_typed())
        .and_then(|m| m.into_decluttered())
        .unwrap()
}

/// Reproducible values in [-2, 2].
pub fn values(n: usize, seed: u64) -> Vec<f32> {
    let mut state = seed;
    (0..n)
        .map(|_| {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1);
            ((state >> 40) as f32 / (1u64 << 24) as f32) * 4.0 - 2.0
        })
        .collect()
}

/// `n` events of `p` particles for the tiny ParT: features, 4-vectors with E > |p|, mask 1.
pub fn tiny_part_inputs(n: usize, p: usize) -> TVec<TValue> {
    let mut vectors = values(n * 4 * p, 2);
    for e in 0..n {
        for k in 0..p {
            let at = |c: usize| e * 4 * p + c * p + k;
            let p2: f32 = (0..3).map(|c| vectors[at(c)].powi(2)).sum();
            vectors[at(3)] = p2.sqrt() + 0.1;
        }
    }
    let data = [values(n * 19 * p, 1), vectors, vec![1.0; n * p]];
    data.iter()
        .zip([19, 4, 1])
        .map(|(v, c)| Tensor::from_shape(&[n, c, p], v).unwrap().into_tvalue())
        .collect()
}

/// The first output of `model` on `inputs`, flattened.
pub fn run(model: TypedModel, inputs: &TVec<TValue>) -> Vec<f32> {
    let out = model.into_runnable().unwrap().run(inputs.clone()).unwrap();
    out[0]
        .to_plain_array_view::<f32>()
        .unwrap()
        .iter()
        .copied()
        .collect()
}

/// The largest absolute difference between two outputs of one length.
pub fn max_difference(a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max)
}
