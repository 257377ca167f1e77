//! The plan a job runs: the producers and filters (nodes) with what they read and write, the
//! paths as steps over them, the end-path modules, and the order that respects every path
//! and every data dependency. [`crate::job::Job::build`] makes it; the executor runs it.

use crate::config::ProcessConfig;
use crate::job::Place;
use crate::module::{DynAnalyzer, Filter, Producer};
use arrow::datatypes::{DataType, SchemaRef};
use std::sync::Arc;

/// What a scheduled producer or filter is.
pub(crate) enum NodeKind {
    Producer(Arc<dyn Producer>),
    Filter(Arc<dyn Filter>),
}

/// A producer or filter with what it reads and writes, resolved against the available columns.
pub(crate) struct Node {
    pub label: String,
    pub type_name: String,
    pub kind: NodeKind,
    pub consumes: Vec<String>,
    /// Full product names (`label.name`) and their declared types.
    pub products: Vec<(String, DataType)>,
    /// Producer nodes whose products this node reads.
    pub deps: Vec<usize>,
}

/// One step of a path: a node, and whether a filter's decision is inverted (`!label`).
#[derive(Clone, Copy)]
pub(crate) struct Step {
    pub node: usize,
    pub inverted: bool,
}

/// A path: its name and steps.
pub(crate) struct PathPlan {
    pub name: String,
    pub steps: Vec<Step>,
}

/// An analyzer or output on an end path.
pub(crate) struct EndModule {
    pub label: String,
    pub type_name: String,
    /// Paths whose passing events it sees (all events when empty).
    pub select: Vec<usize>,
    /// Columns it reads (analyzers) or writes (outputs).
    pub columns: Vec<String>,
    pub deps: Vec<usize>,
    pub kind: EndKind,
}

/// The two kinds of end-path module.
pub(crate) enum EndKind {
    Analyzer(Arc<dyn DynAnalyzer>),
    /// Index into the job's outputs; the schema of what it writes.
    Output(usize, SchemaRef),
}

/// The part of a job that worker threads share.
pub(crate) struct Schedule {
    pub process: ProcessConfig,
    pub nodes: Vec<Node>,
    /// Nodes in an order that respects every path and every data dependency.
    pub order: Vec<usize>,
    pub paths: Vec<PathPlan>,
    pub end_modules: Vec<EndModule>,
    pub source_label: String,
    /// The columns the source promised.
    pub source_schema: SchemaRef,
}

/// A dependency cycle among producers, as "a → b → a", if there is one.
pub(crate) fn find_cycle(nodes: &[Node]) -> Option<String> {
    fn visit(
        n: usize,
        nodes: &[Node],
        state: &mut [u8],
        stack: &mut Vec<usize>,
    ) -> Option<Vec<usize>> {
        state[n] = 1;
        stack.push(n);
        for &d in &nodes[n].deps {
            if state[d] == 1 {
                let start = stack.iter().position(|&s| s == d).unwrap_or(0);
                let mut cycle = stack[start..].to_vec();
                cycle.push(d);
                return Some(cycle);
            }
            if state[d] == 0 {
                if let Some(c) = visit(d, nodes, state, stack) {
                    return Some(c);
                }
            }
        }
        stack.pop();
        state[n] = 2;
        None
    }
    let mut state = vec![0u8; nodes.len()];
    for n in 0..nodes.len() {
        if state[n] == 0 {
            if let Some(cycle) = visit(n, nodes, &mut state, &mut Vec::new()) {
                return Some(
                    cycle
                        .iter()
                        .rev()
                        .map(|&i| nodes[i].label.as_str())
                        .collect::<Vec<_>>()
                        .join(" → "),
                );
            }
        }
    }
    None
}

/// An order of the nodes on paths in which each runs after its predecessors on every path
/// and after the producers it reads, so that it runs once per batch for the union of the
/// events its paths still hold.
pub(crate) fn schedule_order(nodes: &[Node], paths: &[PathPlan]) -> Result<Vec<usize>, String> {
    let on_path: Vec<bool> = (0..nodes.len())
        .map(|n| paths.iter().any(|p| p.steps.iter().any(|s| s.node == n)))
        .collect();
    let mut preds: Vec<Vec<usize>> = vec![Vec::new(); nodes.len()];
    for p in paths {
        for w in p.steps.windows(2) {
            preds[w[1].node].push(w[0].node);
        }
    }
    for (n, node) in nodes.iter().enumerate() {
        preds[n].extend(node.deps.iter().copied().filter(|&d| on_path[d]));
    }
    let mut placed = vec![false; nodes.len()];
    let mut order = Vec::new();
    loop {
        let next = (0..nodes.len())
            .find(|&n| on_path[n] && !placed[n] && preds[n].iter().all(|&p| placed[p]));
        match next {
            Some(n) => {
                placed[n] = true;
                order.push(n);
            }
            None => break,
        }
    }
    let stuck: Vec<&str> = (0..nodes.len())
        .filter(|&n| on_path[n] && !placed[n])
        .map(|n| nodes[n].label.as_str())
        .collect();
    if stuck.is_empty() {
        Ok(order)
    } else {
        Err(format!(
            "paths order modules inconsistently (or a module on a path reads a product of a module after it): {}",
            stuck.join(", ")
        ))
    }
}

/// Warnings for modules that never run: a producer or filter on no path that nothing consumes,
/// an analyzer or output on no end path (`end_paths`: each end path's members).
pub(crate) fn unused_warnings(
    nodes: &[Node],
    paths: &[PathPlan],
    end: &[EndModule],
    end_paths: &[(String, Vec<usize>)],
) -> Vec<String> {
    let mut warnings = Vec::new();
    let consumed: Vec<usize> = nodes
        .iter()
        .flat_map(|n| n.deps.iter().copied())
        .chain(end.iter().flat_map(|e| e.deps.iter().copied()))
        .collect();
    for (i, n) in nodes.iter().enumerate() {
        let scheduled = paths.iter().any(|p| p.steps.iter().any(|s| s.node == i));
        if !scheduled && (matches!(n.kind, NodeKind::Filter(_)) || !consumed.contains(&i)) {
            warnings.push(format!(
                "{} is on no path and nothing consumes it: it never runs",
                Place::Module(&n.label, &n.type_name)
            ));
        }
    }
    for (i, e) in end.iter().enumerate() {
        if !end_paths.iter().any(|(_, m)| m.contains(&i)) {
            warnings.push(format!(
                "{} is on no end path: it never runs",
                Place::Module(&e.label, &e.type_name)
            ));
        }
    }
    warnings
}
