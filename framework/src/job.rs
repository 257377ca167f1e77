//! A job: the modules of a config, built and checked, with the schedule that runs them.
//!
//! Everything that can be checked without reading events is checked here, and every problem
//! is reported at once: unknown module types and parameters, labels on paths that nobody
//! defined, modules on the wrong kind of path, columns that nobody produces or that have the
//! wrong type, dependency cycles, and paths that order shared modules inconsistently.

use crate::column::{ColumnSpec, ProductSpec, type_name};
use crate::config::{Config, EndModuleKeys, ModuleConfig, OnError, ProcessConfig, SourceKeys};
use crate::error::{ConfigError, FrameworkError, did_you_mean};
use crate::mapping::MappedSource;
use crate::module::{BuildContext, DynAnalyzer, Filter, ModuleKind, Output, Producer, Source};
use crate::registry::{Built, Registry};
use arrow::datatypes::{DataType, Field, FieldRef, Schema, SchemaRef};
use std::collections::HashMap;
use std::path::PathBuf;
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
    /// Index into [`Job::outputs`]; the schema of what it writes.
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

/// A built and validated job, ready to run.
pub struct Job {
    pub(crate) schedule: Schedule,
    pub(crate) source: Box<dyn Source>,
    pub(crate) outputs: Vec<Box<dyn Output>>,
    /// Where outputs and reports go.
    pub out_dir: PathBuf,
    /// Problems that do not stop the job (modules that never run, ...).
    pub warnings: Vec<String>,
}

struct Defined {
    config: ModuleConfig,
    kind: ModuleKind,
    built: Built,
}

impl Job {
    /// Builds every module of `config` and checks that they fit together.
    pub fn build(
        config: Config,
        registry: &Registry,
        out_dir: PathBuf,
    ) -> Result<Job, FrameworkError> {
        let mut errors: Vec<ConfigError> = Vec::new();
        let anchors = &config.anchors;
        let ctx = |label: &str| BuildContext {
            label: label.to_string(),
            out_dir: out_dir.clone(),
        };
        if config.process.batch_size == 0 {
            errors.push(ConfigError::new(
                "[process]",
                "batch_size must be at least 1",
            ));
        }

        let source_place = format!("source ({})", config.source.type_name);
        let mut source_config = config.source.clone();
        let source_keys = source_config.take_source_keys().unwrap_or_else(|msgs| {
            errors.extend(msgs.into_iter().map(|m| ConfigError::new(&source_place, m)));
            SourceKeys::default()
        });
        let source = match registry.get(&config.source.type_name) {
            None => {
                errors.push(ConfigError::new(
                    &source_place,
                    registry.unknown_type_message(&config.source.type_name),
                ));
                None
            }
            Some(t) if t.kind != ModuleKind::Source => {
                errors.push(ConfigError::new(
                    &source_place,
                    format!("is a {}, not a source", t.kind),
                ));
                None
            }
            Some(t) => match t.build(
                &anchors.resolve_table("source", &source_config.params, &t.path_params()),
                &ctx("source"),
            ) {
                Ok(Built::Source(s)) => MappedSource::wrap(s, &source_keys)
                    .map_err(|msgs| {
                        errors.extend(msgs.into_iter().map(|m| ConfigError::new(&source_place, m)))
                    })
                    .ok(),
                Ok(_) => None,
                Err(msgs) => {
                    errors.extend(msgs.into_iter().map(|m| ConfigError::new(&source_place, m)));
                    None
                }
            },
        };

        let mut defined: Vec<Defined> = Vec::new();
        let mut end_keys: HashMap<String, EndModuleKeys> = HashMap::new();
        for m in &config.modules {
            let place = format!("module '{}' ({})", m.label, m.type_name);
            let Some(t) = registry.get(&m.type_name) else {
                errors.push(ConfigError::new(
                    &place,
                    registry.unknown_type_message(&m.type_name),
                ));
                continue;
            };
            if t.kind == ModuleKind::Source {
                errors.push(ConfigError::new(&place, "is a source: use it in [source]"));
                continue;
            }
            let mut m = m.clone();
            if matches!(t.kind, ModuleKind::Output | ModuleKind::Analyzer) {
                match m.take_end_module_keys(t.kind == ModuleKind::Output) {
                    Ok(keys) => {
                        end_keys.insert(m.label.clone(), keys);
                    }
                    Err(msgs) => {
                        errors.extend(msgs.into_iter().map(|msg| ConfigError::new(&place, msg)));
                        continue;
                    }
                }
            }
            let key = format!("modules.{}", m.label);
            let params = anchors.resolve_table(&key, &m.params, &t.path_params());
            match t.build(&params, &ctx(&m.label)) {
                Ok(built) => defined.push(Defined {
                    config: m,
                    kind: t.kind,
                    built,
                }),
                Err(msgs) => {
                    errors.extend(msgs.into_iter().map(|msg| ConfigError::new(&place, msg)))
                }
            }
        }

        // A module that failed to build has reported it; its products are not known, so a
        // column of one (`label.x`) is not checked rather than reported as missing.
        let unbuilt: Vec<String> = config
            .modules
            .iter()
            .map(|m| m.label.clone())
            .filter(|l| !defined.iter().any(|d| &d.config.label == l))
            .collect();
        let of_unbuilt = |name: &str| {
            name.split_once('.')
                .is_some_and(|(label, _)| unbuilt.iter().any(|u| u == label))
        };
        let checkable = |specs: &[ColumnSpec]| -> Vec<ColumnSpec> {
            specs
                .iter()
                .filter(|c| !of_unbuilt(&c.name))
                .cloned()
                .collect()
        };

        // Columns known before the first event: the source's, then every product.
        let mut available: Vec<FieldRef> = source
            .as_ref()
            .map(|s| s.schema().fields().iter().cloned().collect())
            .unwrap_or_default();
        let source_columns: Vec<String> = available.iter().map(|f| f.name().clone()).collect();
        let origin = source.as_ref().map(|s| s.origin()).unwrap_or_default();
        let where_from = |column: &str| match source_columns.iter().any(|c| c == column) {
            true => format!(" in {origin}"),
            false => String::new(),
        };
        let mut producer_of: HashMap<String, usize> = HashMap::new();
        let mut nodes: Vec<Node> = Vec::new();
        let mut node_of_label: HashMap<String, usize> = HashMap::new();
        let mut end_defs: Vec<Defined> = Vec::new();
        let mut node_consumes: Vec<(String, Vec<ColumnSpec>)> = Vec::new();
        for d in defined {
            let (kind, consumes, products) = match d.built {
                Built::Producer(p) => {
                    let products = p.produces();
                    (NodeKind::Producer(p.clone()), p.consumes(), products)
                }
                Built::Filter(f) => (NodeKind::Filter(f.clone()), f.consumes(), Vec::new()),
                other => {
                    end_defs.push(Defined { built: other, ..d });
                    continue;
                }
            };
            let idx = nodes.len();
            let products: Vec<(String, DataType)> = products
                .into_iter()
                .map(|ProductSpec { name, data_type }| {
                    (format!("{}.{name}", d.config.label), data_type)
                })
                .collect();
            for (name, dt) in &products {
                producer_of.insert(name.clone(), idx);
                available.push(Arc::new(Field::new(name, dt.clone(), true)));
            }
            node_of_label.insert(d.config.label.clone(), idx);
            nodes.push(Node {
                label: d.config.label.clone(),
                type_name: d.config.type_name.clone(),
                kind,
                consumes: consumes.iter().map(|c| c.name.clone()).collect(),
                products,
                deps: Vec::new(),
            });
            node_consumes.push((
                format!("module '{}' ({})", d.config.label, d.config.type_name),
                consumes,
            ));
        }
        // Checked once all products are known: a module may read a product of one declared later.
        // Without the source's columns, every check of a consumed column would be noise.
        let mut column_errors = Vec::new();
        for (node, (place, consumes)) in nodes.iter_mut().zip(&node_consumes) {
            node.deps = check_consumes(
                place,
                &checkable(consumes),
                &available,
                &producer_of,
                &where_from,
                &mut column_errors,
            );
        }

        let path_names: Vec<String> = config.paths.iter().map(|p| p.name.clone()).collect();
        let end_labels: HashMap<&str, ModuleKind> = end_defs
            .iter()
            .map(|d| (d.config.label.as_str(), d.kind))
            .collect();
        let known_labels: Vec<&str> = config.modules.iter().map(|m| m.label.as_str()).collect();
        let mut paths = Vec::new();
        for p in &config.paths {
            let place = format!("path '{}'", p.name);
            let mut steps: Vec<Step> = Vec::new();
            for entry in &p.modules {
                let (inverted, label) = match entry.strip_prefix('!') {
                    Some(l) => (true, l),
                    None => (false, entry.as_str()),
                };
                if let Some(&node) = node_of_label.get(label) {
                    if inverted && matches!(nodes[node].kind, NodeKind::Producer(_)) {
                        errors.push(ConfigError::new(
                            &place,
                            format!("'!{label}': only filters can be inverted"),
                        ));
                    }
                    if steps.iter().any(|s| s.node == node) {
                        errors.push(ConfigError::new(&place, format!("'{label}' appears twice")));
                    }
                    steps.push(Step { node, inverted });
                } else if let Some(kind) = end_labels.get(label) {
                    errors.push(ConfigError::new(
                        &place,
                        format!("'{label}' is an {kind}: put it on an end path"),
                    ));
                } else if !known_labels.contains(&label) {
                    errors.push(ConfigError::new(
                        &place,
                        format!(
                            "no module '{label}'{}",
                            did_you_mean(label, known_labels.iter().copied())
                        ),
                    ));
                }
            }
            paths.push(PathPlan {
                name: p.name.clone(),
                steps,
            });
        }

        let mut trigger_fields = available.clone();
        for p in &config.paths {
            trigger_fields.push(Arc::new(Field::new(
                format!("path.{}", p.name),
                DataType::Boolean,
                true,
            )));
        }
        let mut end_modules = Vec::new();
        let mut outputs: Vec<Box<dyn Output>> = Vec::new();
        for d in end_defs {
            let place = format!("module '{}' ({})", d.config.label, d.config.type_name);
            let keys = end_keys.remove(&d.config.label).unwrap_or_default();
            let mut select = Vec::new();
            for s in &keys.select_events {
                match path_names.iter().position(|p| p == s) {
                    Some(i) => select.push(i),
                    None => errors.push(ConfigError::new(
                        &place,
                        format!(
                            "select_events: no path '{s}'{}",
                            did_you_mean(s, path_names.iter().map(String::as_str))
                        ),
                    )),
                }
            }
            let (columns, deps, kind) = match d.built {
                Built::Analyzer(a) => {
                    let consumes = a.consumes();
                    let deps = check_consumes(
                        &place,
                        &checkable(&consumes),
                        &trigger_fields,
                        &producer_of,
                        &where_from,
                        &mut column_errors,
                    );
                    (
                        consumes.into_iter().map(|c| c.name).collect(),
                        deps,
                        EndKind::Analyzer(a),
                    )
                }
                Built::Output(o) => {
                    let patterns: Option<Vec<String>> = keys
                        .columns
                        .as_ref()
                        .map(|ps| ps.iter().filter(|p| !of_unbuilt(p)).cloned().collect());
                    let fields = resolve_columns(
                        &place,
                        patterns.as_deref(),
                        &trigger_fields,
                        &mut column_errors,
                    );
                    let names: Vec<String> = fields.iter().map(|f| f.name().clone()).collect();
                    let deps = dedup(
                        names
                            .iter()
                            .filter_map(|n| producer_of.get(n).copied())
                            .collect(),
                    );
                    outputs.push(o);
                    (
                        names,
                        deps,
                        EndKind::Output(outputs.len() - 1, Arc::new(Schema::new(fields))),
                    )
                }
                _ => continue,
            };
            end_modules.push(EndModule {
                label: d.config.label.clone(),
                type_name: d.config.type_name.clone(),
                select,
                columns,
                deps,
                kind,
            });
        }
        let end_index: HashMap<&str, usize> = end_modules
            .iter()
            .enumerate()
            .map(|(i, m)| (m.label.as_str(), i))
            .collect();
        let mut end_paths = Vec::new();
        for p in &config.endpaths {
            let place = format!("endpath '{}'", p.name);
            if path_names.contains(&p.name) {
                errors.push(ConfigError::new(&place, "has the name of a path"));
            }
            let mut members = Vec::new();
            for label in &p.modules {
                if let Some(&i) = end_index.get(label.as_str()) {
                    members.push(i);
                } else if let Some(&n) = node_of_label.get(label.trim_start_matches('!')) {
                    let what = match nodes[n].kind {
                        NodeKind::Filter(_) => {
                            "is a filter: filters cannot run on end paths (use select_events)"
                        }
                        NodeKind::Producer(_) => {
                            "is a producer: producers run on paths, or on demand when consumed"
                        }
                    };
                    errors.push(ConfigError::new(&place, format!("'{label}' {what}")));
                } else if !known_labels.contains(&label.as_str()) {
                    errors.push(ConfigError::new(
                        &place,
                        format!(
                            "no module '{label}'{}",
                            did_you_mean(label, known_labels.iter().copied())
                        ),
                    ));
                }
            }
            end_paths.push((p.name.clone(), members));
        }

        if source.is_some() {
            errors.extend(column_errors);
        }
        if let Some(cycle) = find_cycle(&nodes) {
            errors.push(ConfigError::new(
                "schedule",
                format!("producers depend on each other in a cycle: {cycle}"),
            ));
        }
        let order = match schedule_order(&nodes, &paths) {
            Ok(order) => order,
            Err(message) => {
                errors.push(ConfigError::new("schedule", message));
                Vec::new()
            }
        };
        let warnings = unused_warnings(&nodes, &paths, &end_modules, &end_paths);
        // An analyzer or output on no end path never runs (and is warned about).
        let mut index = 0;
        end_modules.retain(|_| {
            index += 1;
            end_paths
                .iter()
                .any(|(_, members)| members.contains(&(index - 1)))
        });
        match source {
            Some(source) if errors.is_empty() => Ok(Job {
                schedule: Schedule {
                    source_schema: source.schema(),
                    process: config.process,
                    nodes,
                    order,
                    paths,
                    end_modules,
                    source_label: config.source.type_name,
                },
                source,
                outputs,
                out_dir,
                warnings,
            }),
            _ => Err(FrameworkError::Config(errors)),
        }
    }

    /// How the job handles a module's failure on one event.
    pub fn on_error(&self) -> OnError {
        self.schedule.process.on_error
    }
}

/// Checks that every consumed column exists with the right type; returns the producer nodes
/// it depends on.
fn check_consumes(
    place: &str,
    consumes: &[ColumnSpec],
    available: &[FieldRef],
    producer_of: &HashMap<String, usize>,
    where_from: &dyn Fn(&str) -> String,
    errors: &mut Vec<ConfigError>,
) -> Vec<usize> {
    let mut deps = Vec::new();
    for c in consumes {
        match available.iter().find(|f| f.name() == &c.name) {
            None => {
                let hint = if c.name.starts_with("path.") {
                    " (trigger results exist only for end-path modules)".to_string()
                } else {
                    did_you_mean(&c.name, available.iter().map(|f| f.name().as_str()))
                };
                errors.push(ConfigError::new(
                    place,
                    format!("consumes column '{}', which neither the source nor any producer provides{hint}", c.name),
                ));
            }
            Some(f) if !c.ty.accepts(f.data_type()) => errors.push(ConfigError::new(
                place,
                format!(
                    "consumes column '{}' as {}, but it is {}{}",
                    c.name,
                    c.ty,
                    type_name(f.data_type()),
                    where_from(&c.name)
                ),
            )),
            Some(_) => deps.extend(producer_of.get(&c.name).copied()),
        }
    }
    dedup(deps)
}

fn dedup(mut v: Vec<usize>) -> Vec<usize> {
    v.sort_unstable();
    v.dedup();
    v
}

/// The fields an output writes: all columns, or those matching its names and globs in order.
fn resolve_columns(
    place: &str,
    patterns: Option<&[String]>,
    fields: &[FieldRef],
    errors: &mut Vec<ConfigError>,
) -> Vec<FieldRef> {
    let Some(patterns) = patterns else {
        return fields.to_vec();
    };
    let mut out: Vec<FieldRef> = Vec::new();
    for p in patterns {
        let pattern = match glob::Pattern::new(p) {
            Ok(pattern) => pattern,
            Err(e) => {
                errors.push(ConfigError::new(
                    place,
                    format!("columns: bad pattern '{p}': {e}"),
                ));
                continue;
            }
        };
        let matched: Vec<&FieldRef> = fields
            .iter()
            .filter(|f| pattern.matches(f.name()))
            .collect();
        if matched.is_empty() {
            errors.push(ConfigError::new(
                place,
                format!(
                    "columns: '{p}' matches no column{}",
                    did_you_mean(p, fields.iter().map(|f| f.name().as_str()))
                ),
            ));
        }
        for f in matched {
            if !out.iter().any(|o| o.name() == f.name()) {
                out.push(f.clone());
            }
        }
    }
    out
}

/// A dependency cycle among producers, as "a → b → a", if there is one.
fn find_cycle(nodes: &[Node]) -> Option<String> {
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
fn schedule_order(nodes: &[Node], paths: &[PathPlan]) -> Result<Vec<usize>, String> {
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

fn unused_warnings(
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
                "module '{}' ({}) is on no path and nothing consumes it: it never runs",
                n.label, n.type_name
            ));
        }
    }
    for (i, e) in end.iter().enumerate() {
        if !end_paths.iter().any(|(_, m)| m.contains(&i)) {
            warnings.push(format!(
                "module '{}' ({}) is on no end path: it never runs",
                e.label, e.type_name
            ));
        }
    }
    warnings
}

#[cfg(test)]
mod tests;
