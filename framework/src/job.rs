//! A job: the modules of a config, built and checked, with the schedule that runs them.
//!
//! Everything that can be checked without reading events is checked here, and every problem
//! is reported at once: unknown module types and parameters, labels on paths that nobody
//! defined, modules on the wrong kind of path, columns that nobody produces or that have the
//! wrong type, dependency cycles, and paths that order shared modules inconsistently.
//!
//! [`Job::build`] runs the planner's steps in order, each adding what it learns and every
//! problem it finds: the source, the modules, the nodes (producers and filters) with the
//! columns they read, the paths, the end-path modules, the end paths, and the schedule
//! ([`crate::schedule`]).

mod columns;
mod place;

use crate::config::{Config, EndModuleKeys, ModuleConfig, OnError, PathConfig};
use crate::error::{ConfigError, FrameworkError, did_you_mean};
use crate::mapping::MappedSource;
use crate::module::{BuildContext, ModuleKind, Output, Source};
use crate::registry::{Built, Registry};
use crate::schedule::{
    EndKind, EndModule, Node, NodeKind, PathPlan, Schedule, Step, find_cycle, schedule_order,
    unused_warnings,
};
use arrow::datatypes::{DataType, Schema};
use columns::Columns;
pub(crate) use place::Place;
use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::Arc;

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

/// A module of the config, built.
struct Defined {
    config: ModuleConfig,
    kind: ModuleKind,
    built: Built,
}

/// The producers and filters as nodes, and the end-path modules still to place.
struct Nodes {
    nodes: Vec<Node>,
    by_label: HashMap<String, usize>,
    end: Vec<Defined>,
}

/// The build in progress: the config, the registry, and every problem found so far.
struct Planner<'a> {
    config: &'a Config,
    registry: &'a Registry,
    out_dir: &'a PathBuf,
    errors: Vec<ConfigError>,
    /// Problems with columns, added to `errors` only when the source was built: without its
    /// columns every check of a consumed column would be noise.
    column_errors: Vec<ConfigError>,
}

impl Job {
    /// Builds every module of `config` and checks that they fit together.
    pub fn build(
        config: Config,
        registry: &Registry,
        out_dir: PathBuf,
    ) -> Result<Job, FrameworkError> {
        let mut planner = Planner {
            config: &config,
            registry,
            out_dir: &out_dir,
            errors: Vec::new(),
            column_errors: Vec::new(),
        };
        if config.process.batch_size == 0 {
            planner
                .errors
                .push(Place::Process.error("batch_size must be at least 1"));
        }
        let source = planner.source();
        let (defined, end_keys) = planner.modules();
        let unbuilt = config
            .modules
            .iter()
            .map(|m| m.label.clone())
            .filter(|l| !defined.iter().any(|d| &d.config.label == l))
            .collect();
        let mut columns = Columns::new(source.as_deref(), unbuilt);
        let Nodes {
            nodes,
            by_label,
            end,
        } = planner.nodes(defined, &mut columns);
        let paths = planner.paths(&nodes, &by_label, &end);
        let (mut end_modules, outputs) = planner.end_modules(end, end_keys, &columns);
        let end_paths = planner.end_paths(&end_modules, &nodes, &by_label);
        if source.is_some() {
            let column_errors = std::mem::take(&mut planner.column_errors);
            planner.errors.extend(column_errors);
        }
        planner.check_cycles(&nodes);
        let order = planner.order(&nodes, &paths);
        let warnings = unused_warnings(&nodes, &paths, &end_modules, &end_paths);
        // An analyzer or output on no end path never runs (and is warned about).
        let mut index = 0;
        end_modules.retain(|_| {
            index += 1;
            end_paths
                .iter()
                .any(|(_, members)| members.contains(&(index - 1)))
        });
        let errors = planner.errors;
        match source {
            Some(source) if errors.is_empty() => Ok(Job {
                schedule: Schedule {
                    source_schema: source.schema(),
                    process: config.process.clone(),
                    nodes,
                    order,
                    paths,
                    end_modules,
                    source_label: config.source.type_name.clone(),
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

impl Planner<'_> {
    fn context(&self, label: &str) -> BuildContext {
        BuildContext {
            label: label.to_string(),
            out_dir: self.out_dir.clone(),
        }
    }

    /// The source, wrapped in its renames and casts.
    fn source(&mut self) -> Option<Box<dyn Source>> {
        let config = &self.config.source;
        let place = Place::Source(&config.type_name);
        let mut source_config = config.clone();
        let keys = source_config.take_source_keys().unwrap_or_else(|msgs| {
            self.errors.extend(place.errors(msgs));
            Default::default()
        });
        let t = match self.registry.get(&config.type_name) {
            None => {
                let message = self.registry.unknown_type_message(&config.type_name);
                self.errors.push(place.error(message));
                return None;
            }
            Some(t) if t.kind != ModuleKind::Source => {
                self.errors
                    .push(place.error(format!("is a {}, not a source", t.kind)));
                return None;
            }
            Some(t) => t,
        };
        let params =
            self.config
                .anchors
                .resolve_table("source", &source_config.params, &t.path_params());
        match t.build(&params, &self.context("source")) {
            Ok(Built::Source(s)) => MappedSource::wrap(s, &keys)
                .map_err(|msgs| self.errors.extend(place.errors(msgs)))
                .ok(),
            Ok(_) => None,
            Err(msgs) => {
                self.errors.extend(place.errors(msgs));
                None
            }
        }
    }

    /// Every module built, with the end-path keys (`select_events`, `columns`) of analyzers
    /// and outputs taken out of their parameters.
    fn modules(&mut self) -> (Vec<Defined>, HashMap<String, EndModuleKeys>) {
        let mut defined = Vec::new();
        let mut end_keys = HashMap::new();
        for m in &self.config.modules {
            let place = Place::Module(&m.label, &m.type_name);
            let Some(t) = self.registry.get(&m.type_name) else {
                let message = self.registry.unknown_type_message(&m.type_name);
                self.errors.push(place.error(message));
                continue;
            };
            if t.kind == ModuleKind::Source {
                self.errors
                    .push(place.error("is a source: use it in [source]"));
                continue;
            }
            let mut m = m.clone();
            if matches!(t.kind, ModuleKind::Output | ModuleKind::Analyzer) {
                match m.take_end_module_keys(t.kind == ModuleKind::Output) {
                    Ok(keys) => {
                        end_keys.insert(m.label.clone(), keys);
                    }
                    Err(msgs) => {
                        self.errors.extend(place.errors(msgs));
                        continue;
                    }
                }
            }
            let key = format!("modules.{}", m.label);
            let params = self
                .config
                .anchors
                .resolve_table(&key, &m.params, &t.path_params());
            match t.build(&params, &self.context(&m.label)) {
                Ok(built) => defined.push(Defined {
                    config: m,
                    kind: t.kind,
                    built,
                }),
                Err(msgs) => self.errors.extend(place.errors(msgs)),
            }
        }
        (defined, end_keys)
    }

    /// The producers and filters as nodes, their products added to `columns` and what they
    /// read checked once all products are known (a module may read a product of one declared
    /// later).
    fn nodes(&mut self, defined: Vec<Defined>, columns: &mut Columns) -> Nodes {
        let mut nodes: Vec<Node> = Vec::new();
        let mut by_label = HashMap::new();
        let mut end = Vec::new();
        let mut consumed = Vec::new();
        for d in defined {
            let (kind, consumes, products) = match d.built {
                Built::Producer(p) => {
                    let products = p.produces();
                    (NodeKind::Producer(p.clone()), p.consumes(), products)
                }
                Built::Filter(f) => (NodeKind::Filter(f.clone()), f.consumes(), Vec::new()),
                other => {
                    end.push(Defined { built: other, ..d });
                    continue;
                }
            };
            let products: Vec<(String, DataType)> = products
                .into_iter()
                .map(|p| (format!("{}.{}", d.config.label, p.name), p.data_type))
                .collect();
            columns.add_products(nodes.len(), &products);
            by_label.insert(d.config.label.clone(), nodes.len());
            nodes.push(Node {
                label: d.config.label,
                type_name: d.config.type_name,
                kind,
                consumes: consumes.iter().map(|c| c.name.clone()).collect(),
                products,
                deps: Vec::new(),
            });
            consumed.push(consumes);
        }
        for (node, consumes) in nodes.iter_mut().zip(&consumed) {
            let place = Place::Module(&node.label, &node.type_name);
            node.deps =
                columns.check_consumes(&place, consumes, &columns.fields, &mut self.column_errors);
        }
        Nodes {
            nodes,
            by_label,
            end,
        }
    }

    /// Each path as steps over the nodes; labels that are not producers or filters named.
    fn paths(
        &mut self,
        nodes: &[Node],
        by_label: &HashMap<String, usize>,
        end: &[Defined],
    ) -> Vec<PathPlan> {
        self.config
            .paths
            .iter()
            .map(|p| PathPlan {
                name: p.name.clone(),
                steps: self.steps(p, nodes, by_label, end),
            })
            .collect()
    }

    fn steps(
        &mut self,
        path: &PathConfig,
        nodes: &[Node],
        by_label: &HashMap<String, usize>,
        end: &[Defined],
    ) -> Vec<Step> {
        let place = Place::Path(&path.name);
        let mut steps: Vec<Step> = Vec::new();
        for entry in &path.modules {
            let (inverted, label) = match entry.strip_prefix('!') {
                Some(l) => (true, l),
                None => (false, entry.as_str()),
            };
            if let Some(&node) = by_label.get(label) {
                if inverted && matches!(nodes[node].kind, NodeKind::Producer(_)) {
                    self.errors
                        .push(place.error(format!("'!{label}': only filters can be inverted")));
                }
                if steps.iter().any(|s| s.node == node) {
                    self.errors
                        .push(place.error(format!("'{label}' appears twice")));
                }
                steps.push(Step { node, inverted });
            } else if let Some(d) = end.iter().find(|d| d.config.label == label) {
                self.errors.push(
                    place.error(format!("'{label}' is an {}: put it on an end path", d.kind)),
                );
            } else if let Some(message) = self.unknown_label(label) {
                self.errors.push(place.error(message));
            }
        }
        steps
    }

    /// "no module 'x' (did you mean 'y'?)" for a label no module of the config has.
    fn unknown_label(&self, label: &str) -> Option<String> {
        let known = self.config.modules.iter().map(|m| m.label.as_str());
        if known.clone().any(|k| k == label) {
            return None;
        }
        Some(format!("no module '{label}'{}", did_you_mean(label, known)))
    }

    /// The analyzers and outputs with the events they see (`select_events`) and the columns
    /// they read or write, checked against every column and the trigger results.
    fn end_modules(
        &mut self,
        end: Vec<Defined>,
        mut end_keys: HashMap<String, EndModuleKeys>,
        columns: &Columns,
    ) -> (Vec<EndModule>, Vec<Box<dyn Output>>) {
        let path_names: Vec<&str> = self.config.paths.iter().map(|p| p.name.as_str()).collect();
        let fields = columns.with_trigger_results(path_names.iter().copied());
        let mut modules = Vec::new();
        let mut outputs: Vec<Box<dyn Output>> = Vec::new();
        for d in end {
            let place = Place::Module(&d.config.label, &d.config.type_name);
            let keys = end_keys.remove(&d.config.label).unwrap_or_default();
            let mut select = Vec::new();
            for s in &keys.select_events {
                match path_names.iter().position(|p| p == s) {
                    Some(i) => select.push(i),
                    None => self.errors.push(place.error(format!(
                        "select_events: no path '{s}'{}",
                        did_you_mean(s, path_names.iter().copied())
                    ))),
                }
            }
            let (names, deps, kind) = match d.built {
                Built::Analyzer(a) => {
                    let consumes = a.consumes();
                    let deps =
                        columns.check_consumes(&place, &consumes, &fields, &mut self.column_errors);
                    let names = consumes.into_iter().map(|c| c.name).collect();
                    (names, deps, EndKind::Analyzer(a))
                }
                Built::Output(o) => {
                    let written = columns.resolve_output(
                        &place,
                        keys.columns.as_deref(),
                        &fields,
                        &mut self.column_errors,
                    );
                    let names: Vec<String> = written.iter().map(|f| f.name().clone()).collect();
                    let deps = columns.producers(&names);
                    outputs.push(o);
                    let kind = EndKind::Output(outputs.len() - 1, Arc::new(Schema::new(written)));
                    (names, deps, kind)
                }
                _ => continue,
            };
            modules.push(EndModule {
                label: d.config.label.clone(),
                type_name: d.config.type_name.clone(),
                select,
                columns: names,
                deps,
                kind,
            });
        }
        (modules, outputs)
    }

    /// Each end path with its members (indices into `end_modules`); producers and filters on
    /// an end path named.
    fn end_paths(
        &mut self,
        end_modules: &[EndModule],
        nodes: &[Node],
        by_label: &HashMap<String, usize>,
    ) -> Vec<(String, Vec<usize>)> {
        let mut end_paths = Vec::new();
        for p in &self.config.endpaths {
            let place = Place::EndPath(&p.name);
            if self.config.paths.iter().any(|q| q.name == p.name) {
                self.errors.push(place.error("has the name of a path"));
            }
            let mut members = Vec::new();
            for label in &p.modules {
                if let Some(i) = end_modules.iter().position(|m| &m.label == label) {
                    members.push(i);
                } else if let Some(&n) = by_label.get(label.trim_start_matches('!')) {
                    let what = match nodes[n].kind {
                        NodeKind::Filter(_) => {
                            "is a filter: filters cannot run on end paths (use select_events)"
                        }
                        NodeKind::Producer(_) => {
                            "is a producer: producers run on paths, or on demand when consumed"
                        }
                    };
                    self.errors.push(place.error(format!("'{label}' {what}")));
                } else if let Some(message) = self.unknown_label(label) {
                    self.errors.push(place.error(message));
                }
            }
            end_paths.push((p.name.clone(), members));
        }
        end_paths
    }

    /// No producers depending on each other in a cycle.
    fn check_cycles(&mut self, nodes: &[Node]) {
        if let Some(cycle) = find_cycle(nodes) {
            self.errors.push(Place::Schedule.error(format!(
                "producers depend on each other in a cycle: {cycle}"
            )));
        }
    }

    /// The order the nodes run in (empty, with the problem named, if the paths disagree).
    fn order(&mut self, nodes: &[Node], paths: &[PathPlan]) -> Vec<usize> {
        schedule_order(nodes, paths).unwrap_or_else(|message| {
            self.errors.push(Place::Schedule.error(message));
            Vec::new()
        })
    }
}

#[cfg(test)]
mod tests;
