//! A graph pass over the ONNX protobuf that folds `If` nodes whose condition is decidable
//! before any data is seen (from static shapes and constant folding) into their taken branch.
//!
//! Why: PyTorch exporters wrap shape-dependent Python code in `If` nodes, e.g. weaver's ParT
//! exports `x_cls.squeeze(0)` as `If(Shape(x)[0] == 1, Squeeze, Identity)`. The two branches
//! give outputs of different rank, which tract's shape inference refuses, although the
//! condition is always true for these models. Folding it here, before tract sees the graph,
//! keeps the file on disk untouched and works for any `If` of that kind.
//!
//! The condition is decided by tract itself on a probe model made of the condition's
//! ancestors only: it is typed and decluttered with the model's symbolic input shapes, and
//! the `If` is folded only when the condition ends up a constant. Undecidable `If`s are left
//! for tract to handle (or refuse) as they are.

use std::collections::{HashMap, HashSet};
use tract_onnx::pb::{GraphProto, ModelProto, NodeProto, ValueInfoProto};
use tract_onnx::prelude::*;

/// One `If` the pass replaced by a branch.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FoldedIf {
    /// The node name (or its first output when unnamed).
    pub node: String,
    /// Whether the then-branch was taken.
    pub taken_then: bool,
}

/// Folds every top-level `If` whose condition is a constant for all input shapes; returns them.
///
/// Nested `If`s brought up by an inlined branch are considered in turn. An error means the
/// graph itself is malformed (a branch missing or with the wrong number of outputs).
pub fn fold_static_ifs(model: &mut ModelProto) -> Result<Vec<FoldedIf>, String> {
    let mut folded = Vec::new();
    let mut undecidable: HashSet<String> = HashSet::new();
    loop {
        let Some(graph) = model.graph.as_ref() else {
            return Ok(folded);
        };
        let next = graph
            .node
            .iter()
            .position(|n| n.op_type == "If" && !undecidable.contains(&node_id(n)));
        let Some(index) = next else {
            return Ok(folded);
        };
        let node = &graph.node[index];
        let id = node_id(node);
        match decide_condition(model, index) {
            Some(taken_then) => {
                let graph = model.graph.as_mut().ok_or("model has no graph")?;
                inline_branch(graph, index, taken_then)?;
                folded.push(FoldedIf {
                    node: id,
                    taken_then,
                });
            }
            None => {
                undecidable.insert(id);
            }
        }
    }
}

fn node_id(node: &NodeProto) -> String {
    if node.name.is_empty() {
        node.output.first().cloned().unwrap_or_default()
    } else {
        node.name.clone()
    }
}

/// The condition of the `If` at `index`, when tract folds it to a constant.
///
/// tract's folding of symbolic comparisons is not sound on its own (it folds `M == 1` to
/// false for a symbolic `M`), so the answer counts only if the probe folds to the same
/// constant with every symbolic input dimension set to 1 and to 3 as well.
fn decide_condition(model: &ModelProto, index: usize) -> Option<bool> {
    let probe = condition_probe(model, index)?;
    let symbolic = fold_probe(&probe)?;
    for value in [1, 3] {
        if fold_probe(&with_concrete_dims(&probe, value))? != symbolic {
            return None;
        }
    }
    Some(symbolic)
}

/// The probe with every named (symbolic) input dimension replaced by `value`.
fn with_concrete_dims(probe: &ModelProto, value: i64) -> ModelProto {
    use tract_onnx::pb::tensor_shape_proto::dimension::Value as Dim;
    use tract_onnx::pb::type_proto::Value;
    let mut out = probe.clone();
    for input in out.graph.iter_mut().flat_map(|g| g.input.iter_mut()) {
        if let Some(Value::TensorType(t)) = input.r#type.as_mut().and_then(|t| t.value.as_mut()) {
            for d in t.shape.iter_mut().flat_map(|s| s.dim.iter_mut()) {
                if matches!(d.value, Some(Dim::DimParam(_)) | None) {
                    d.value = Some(Dim::DimValue(value));
                }
            }
        }
    }
    out
}

/// The probe's output if tract folds it to a boolean constant.
fn fold_probe(probe: &ModelProto) -> Option<bool> {
    let inference = tract_onnx::onnx().model_for_proto_model(probe).ok()?;
    let typed = inference.into_typed().ok()?.into_decluttered().ok()?;
    let outlet = *typed.output_outlets().ok()?.first()?;
    let fact = typed.outlet_fact(outlet).ok()?;
    let value = fact.konst.as_ref()?;
    if value.len() != 1 {
        return None;
    }
    value.cast_to_scalar::<bool>().ok()
}

/// A model computing only the condition of the `If` at `index`: its ancestors, the
/// initializers they read, the graph inputs, and the condition as the single output.
fn condition_probe(model: &ModelProto, index: usize) -> Option<ModelProto> {
    let graph = model.graph.as_ref()?;
    let cond = graph.node[index].input.first()?.clone();
    let mut producer: HashMap<&str, usize> = HashMap::new();
    for (i, n) in graph.node[..index].iter().enumerate() {
        for o in &n.output {
            producer.insert(o.as_str(), i);
        }
    }
    let mut keep = vec![false; index];
    let mut used: HashSet<String> = HashSet::new();
    let mut stack = vec![cond.clone()];
    while let Some(name) = stack.pop() {
        if !used.insert(name.clone()) {
            continue;
        }
        if let Some(&i) = producer.get(name.as_str())
            && !keep[i]
        {
            keep[i] = true;
            stack.extend(node_references(&graph.node[i]));
        }
    }
    let mut probe_graph = GraphProto {
        name: format!("{}-probe", graph.name),
        input: graph.input.clone(),
        output: vec![ValueInfoProto {
            name: cond,
            ..Default::default()
        }],
        ..Default::default()
    };
    probe_graph.node = graph.node[..index]
        .iter()
        .zip(&keep)
        .filter(|(_, k)| **k)
        .map(|(n, _)| n.clone())
        .collect();
    probe_graph.initializer = graph
        .initializer
        .iter()
        .filter(|t| used.contains(&t.name))
        .cloned()
        .collect();
    Some(ModelProto {
        ir_version: model.ir_version,
        opset_import: model.opset_import.clone(),
        graph: Some(probe_graph),
        ..Default::default()
    })
}

/// Every tensor name a node reads, including the outer-scope names of its subgraphs.
fn node_references(node: &NodeProto) -> Vec<String> {
    let mut refs: Vec<String> = node
        .input
        .iter()
        .filter(|s| !s.is_empty())
        .cloned()
        .collect();
    for a in &node.attribute {
        for g in a.g.iter().chain(a.graphs.iter()) {
            refs.extend(free_references(g));
        }
    }
    refs
}

/// Names a subgraph reads from enclosing scopes.
fn free_references(graph: &GraphProto) -> Vec<String> {
    let local = local_names(graph);
    graph
        .node
        .iter()
        .flat_map(node_references)
        .filter(|n| !local.contains(n))
        .collect()
}

/// Names defined inside a graph: its inputs, initializers and node outputs.
fn local_names(graph: &GraphProto) -> HashSet<String> {
    let mut names: HashSet<String> = graph.input.iter().map(|i| i.name.clone()).collect();
    names.extend(graph.initializer.iter().map(|t| t.name.clone()));
    names.extend(graph.node.iter().flat_map(|n| n.output.iter().cloned()));
    names
}

/// Replaces the `If` at `index` by the nodes of its taken branch, in place (so the node
/// order stays topological). Names local to the branch get a prefix unique to the `If`; the
/// tensors the branch outputs get the `If`'s output names.
fn inline_branch(graph: &mut GraphProto, index: usize, then_branch: bool) -> Result<(), String> {
    let node = graph.node.remove(index);
    let id = node_id(&node);
    let attr_name = if then_branch {
        "then_branch"
    } else {
        "else_branch"
    };
    let branch = node
        .attribute
        .iter()
        .find(|a| a.name == attr_name)
        .and_then(|a| a.g.clone())
        .ok_or_else(|| format!("If node '{id}' has no {attr_name}"))?;
    if branch.output.len() != node.output.len() {
        return Err(format!(
            "If node '{id}': {attr_name} has {} outputs, the node {}",
            branch.output.len(),
            node.output.len()
        ));
    }
    let prefix = format!("{id}/{attr_name}/");
    let produced: HashSet<&str> = branch
        .node
        .iter()
        .flat_map(|n| n.output.iter().map(String::as_str))
        .collect();
    let mut rename: HashMap<String, String> = local_names(&branch)
        .into_iter()
        .filter(|n| !n.is_empty())
        .map(|n| (n.clone(), format!("{prefix}{n}")))
        .collect();
    let mut identities = Vec::new();
    let mut claimed: HashSet<&str> = HashSet::new();
    for (inner, outer) in branch.output.iter().zip(&node.output) {
        if outer.is_empty() {
            continue;
        }
        if produced.contains(inner.name.as_str()) && claimed.insert(inner.name.as_str()) {
            rename.insert(inner.name.clone(), outer.clone());
        } else {
            // An output that is an outer tensor, an initializer or a repeated output.
            identities.push((inner.name.clone(), outer.clone()));
        }
    }
    let mut nodes: Vec<NodeProto> = branch
        .node
        .iter()
        .map(|n| {
            let mut n = n.clone();
            if !n.name.is_empty() {
                n.name = format!("{prefix}{}", n.name);
            }
            rename_in_node(&mut n, &rename);
            n
        })
        .collect();
    for (k, (inner, outer)) in identities.into_iter().enumerate() {
        let input = rename.get(&inner).cloned().unwrap_or(inner);
        nodes.push(NodeProto {
            name: format!("{prefix}output_identity_{k}"),
            op_type: "Identity".into(),
            input: vec![input],
            output: vec![outer],
            ..Default::default()
        });
    }
    for mut t in branch.initializer {
        t.name = rename.get(&t.name).cloned().unwrap_or(t.name);
        graph.initializer.push(t);
    }
    graph.node.splice(index..index, nodes);
    Ok(())
}

/// Renames a node's inputs and outputs, and the free references of its subgraphs.
fn rename_in_node(node: &mut NodeProto, rename: &HashMap<String, String>) {
    for name in node.input.iter_mut().chain(node.output.iter_mut()) {
        if let Some(new) = rename.get(name.as_str()) {
            *name = new.clone();
        }
    }
    for a in &mut node.attribute {
        for g in a.g.iter_mut().chain(a.graphs.iter_mut()) {
            rename_free_references(g, rename);
        }
    }
}

/// Renames the names a subgraph reads from enclosing scopes (its own names shadow them).
fn rename_free_references(graph: &mut GraphProto, rename: &HashMap<String, String>) {
    let local = local_names(graph);
    let visible: HashMap<String, String> = rename
        .iter()
        .filter(|(k, _)| !local.contains(*k))
        .map(|(k, v)| (k.clone(), v.clone()))
        .collect();
    for n in &mut graph.node {
        for name in n.input.iter_mut() {
            if let Some(new) = visible.get(name.as_str()) {
                *name = new.clone();
            }
        }
        for a in &mut n.attribute {
            for g in a.g.iter_mut().chain(a.graphs.iter_mut()) {
                rename_free_references(g, &visible);
            }
        }
    }
}
