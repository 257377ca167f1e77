//! The ONNX loader: the `If` folding pass on hand-made graphs and on the published models.

mod common;

use common::shared_model;
use hh4b_onnx::{Batching, OnnxModel, Pass, SequenceItem, fold_static_ifs, run_items};
use tract_onnx::pb::tensor_shape_proto::{Dimension, dimension};
use tract_onnx::pb::type_proto::{Tensor as TensorType, Value};
use tract_onnx::pb::{
    AttributeProto, GraphProto, ModelProto, NodeProto, OperatorSetIdProto, TensorProto,
    TensorShapeProto, TypeProto, ValueInfoProto,
};
use tract_onnx::prelude::{Framework, InferenceModelExt};

fn dim(d: &str) -> Dimension {
    let value = match d.parse::<i64>() {
        Ok(v) => dimension::Value::DimValue(v),
        Err(_) => dimension::Value::DimParam(d.into()),
    };
    Dimension {
        value: Some(value),
        ..Default::default()
    }
}

fn tensor_info(name: &str, dims: &[&str]) -> ValueInfoProto {
    let shape = TensorShapeProto {
        dim: dims.iter().map(|d| dim(d)).collect(),
    };
    ValueInfoProto {
        name: name.into(),
        r#type: Some(TypeProto {
            value: Some(Value::TensorType(TensorType {
                elem_type: 1,
                shape: Some(shape),
            })),
            ..Default::default()
        }),
        ..Default::default()
    }
}

fn node(op: &str, inputs: &[&str], outputs: &[&str]) -> NodeProto {
    NodeProto {
        op_type: op.into(),
        name: outputs[0].to_string(),
        input: inputs.iter().map(|s| s.to_string()).collect(),
        output: outputs.iter().map(|s| s.to_string()).collect(),
        ..Default::default()
    }
}

fn int64s(name: &str, dims: &[i64], values: &[i64]) -> TensorProto {
    TensorProto {
        name: name.into(),
        dims: dims.to_vec(),
        data_type: 7,
        int64_data: values.to_vec(),
        ..Default::default()
    }
}

fn graph_attr(name: &str, g: GraphProto) -> AttributeProto {
    AttributeProto {
        name: name.into(),
        r#type: 5,
        g: Some(g),
        ..Default::default()
    }
}

/// `y = If(Shape(x)[0] == 1, Squeeze(x, 0) + 1, x)` for `x` of shape `[lead, N, 4]`: the
/// exporter's class-token pattern. The then-branch reads an initializer of its own and the
/// outer `x`; the else-branch returns the outer tensor itself.
fn squeeze_if_model(lead: &str) -> ModelProto {
    let then_branch = GraphProto {
        name: "then".into(),
        node: vec![
            node("Squeeze", &["x", "axes"], &["squeezed"]),
            node("Add", &["squeezed", "one"], &["out"]),
        ],
        initializer: vec![
            int64s("axes", &[1], &[0]),
            TensorProto {
                name: "one".into(),
                dims: vec![],
                data_type: 1,
                float_data: vec![1.0],
                ..Default::default()
            },
        ],
        output: vec![ValueInfoProto {
            name: "out".into(),
            ..Default::default()
        }],
        ..Default::default()
    };
    let else_branch = GraphProto {
        name: "else".into(),
        output: vec![ValueInfoProto {
            name: "x".into(),
            ..Default::default()
        }],
        ..Default::default()
    };
    let mut if_node = node("If", &["cond"], &["y"]);
    if_node.attribute = vec![
        graph_attr("then_branch", then_branch),
        graph_attr("else_branch", else_branch),
    ];
    let graph = GraphProto {
        name: "g".into(),
        node: vec![
            node("Shape", &["x"], &["shape"]),
            node("Gather", &["shape", "zero"], &["lead"]),
            node("Equal", &["lead", "one_i"], &["cond"]),
            if_node,
        ],
        initializer: vec![int64s("zero", &[], &[0]), int64s("one_i", &[], &[1])],
        input: vec![tensor_info("x", &[lead, "N", "4"])],
        output: vec![ValueInfoProto {
            name: "y".into(),
            ..Default::default()
        }],
        ..Default::default()
    };
    ModelProto {
        ir_version: 8,
        opset_import: vec![OperatorSetIdProto {
            domain: String::new(),
            version: 14,
        }],
        graph: Some(graph),
        ..Default::default()
    }
}

#[test]
fn a_shape_decided_if_is_folded_into_its_then_branch() {
    let mut proto = squeeze_if_model("1");
    let folded = fold_static_ifs(&mut proto).unwrap();
    assert_eq!(folded.len(), 1);
    assert!(folded[0].taken_then);
    let graph = proto.graph.as_ref().unwrap();
    assert!(graph.node.iter().all(|n| n.op_type != "If"));
    // The branch's own names are prefixed; its output takes the If's name.
    assert!(
        graph
            .initializer
            .iter()
            .any(|t| t.name == "y/then_branch/one")
    );
    let model = tract_onnx::onnx()
        .model_for_proto_model(&proto)
        .unwrap()
        .into_optimized()
        .unwrap();
    let fact = model.output_fact(0).unwrap();
    assert_eq!(fact.rank(), 2, "squeezed output [N, 4], got {fact:?}");
}

#[test]
fn an_if_that_depends_on_the_data_is_left_alone() {
    let mut proto = squeeze_if_model("M");
    let folded = fold_static_ifs(&mut proto).unwrap();
    assert!(folded.is_empty(), "{folded:?}");
    let graph = proto.graph.as_ref().unwrap();
    assert!(graph.node.iter().any(|n| n.op_type == "If"));
}

#[test]
fn an_else_branch_returning_an_outer_tensor_becomes_an_identity() {
    let mut proto = squeeze_if_model("2");
    let folded = fold_static_ifs(&mut proto).unwrap();
    assert_eq!(folded.len(), 1);
    assert!(!folded[0].taken_then);
    let graph = proto.graph.as_ref().unwrap();
    let id = graph.node.iter().find(|n| n.op_type == "Identity").unwrap();
    assert_eq!(
        (id.input.as_slice(), id.output.as_slice()),
        (&["x".to_string()][..], &["y".to_string()][..])
    );
}

#[test]
fn sophonak4_loads_as_it_is_on_disk() {
    let model = OnnxModel::load(&shared_model("sophonak4.onnx")).unwrap();
    model
        .expect_inputs(&[("pf_features", 17), ("pf_vectors", 4), ("pf_mask", 1)])
        .unwrap();
    assert_eq!(model.folded_ifs().len(), 1);
    assert!(model.folded_ifs()[0].taken_then);
    // The published tagger is a small ParT: its pair MLP and the attentions of its eight
    // particle and two class blocks are fused as in the paper's model (its eleventh softmax
    // with a bias is the output's, over logits plus a constant), its 44 layer norms replaced,
    // the per-head scales of its ten blocks made broadcast products, 47 sums, differences and
    // products of variable tensors (the residual connections, the key mask, the pair
    // features) run row by row; its exporter computed the full pair matrix, so it has no
    // ScatterND and no triangle of pair indices. Its scores are checked against onnxruntime in sophon_parity.rs.
    assert_eq!(
        Pass::ALL.map(|p| model.rewritten(p)),
        [0, 1, 11, 10, 44, 10, 47, 0],
        "{model:?}"
    );
    let err = model
        .expect_inputs(&[("pf_points", 2)])
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("sophonak4.onnx") && err.contains("pf_features [N, 17, P]"),
        "{err}"
    );
}

#[test]
fn part_tiny_loads_through_the_same_pass_and_runs() {
    let model = OnnxModel::shared(&shared_model("part_tiny_random.onnx")).unwrap();
    assert_eq!(model.folded_ifs().len(), 1);
    let c: Vec<usize> = model.inputs().iter().map(|i| i.channels).collect();
    let item = |len: usize| SequenceItem {
        len,
        inputs: c
            .iter()
            .enumerate()
            .map(|(k, &ch)| {
                (0..ch * len)
                    .map(|j| {
                        if k == c.len() - 1 {
                            1.0
                        } else {
                            ((j % 7) as f32 - 3.0) * 0.1
                        }
                    })
                    .collect()
            })
            .collect(),
    };
    let items = vec![item(5), item(12)];
    let out = run_items(&model, &items, Batching { max_batch: 2 }).unwrap();
    assert_eq!(out.len(), 2);
    for row in &out {
        assert_eq!(row.len(), 138);
        let sum: f32 = row.iter().sum();
        assert!((sum - 1.0).abs() < 1e-4, "softmax sums to {sum}");
    }
    // The same item alone (no padding) gives the same scores as padded in a batch.
    let alone = run_items(&model, &items[..1], Batching { max_batch: 1 }).unwrap();
    let diff = alone[0]
        .iter()
        .zip(&out[0])
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f32::max);
    assert!(diff < 1e-5, "padding changed the scores by {diff}");
    // The cache hands out the same model.
    let again = OnnxModel::shared(&shared_model("part_tiny_random.onnx")).unwrap();
    assert!(std::sync::Arc::ptr_eq(&model, &again));
}

#[test]
fn missing_and_corrupt_files_are_named() {
    let dir = std::env::temp_dir().join(format!("hh4b-onnx-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let missing = dir.join("nope.onnx");
    let err = OnnxModel::load(&missing).unwrap_err().to_string();
    assert!(
        err.contains("nope.onnx") && err.contains("cannot read"),
        "{err}"
    );
    let corrupt = dir.join("corrupt.onnx");
    std::fs::write(&corrupt, b"\x08\x07garbage that is not a protobuf \xff\xff").unwrap();
    let err = OnnxModel::load(&corrupt).unwrap_err().to_string();
    assert!(err.contains("corrupt.onnx"), "{err}");
    let err = OnnxModel::shared(&missing).unwrap_err().to_string();
    assert!(err.contains("nope.onnx"), "{err}");
}
