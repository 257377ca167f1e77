//! An ONNX model loaded with tract, once per process, shared by every thread.
//!
//! Models follow the weaver convention: every input is `[N, C, P]` (batch, channels,
//! particles) with `N` and `P` dynamic, and the first output is `[N, K]`. The file is read as
//! it is on disk; [`fold_static_ifs`] removes exporter-made `If`s before tract sees it, and
//! after tract's decluttering the [`Pass`]es run in order: a faster `ScatterND`, chains of
//! 1×1 convolutions as one operator, the attention bias added inside the softmax, which then
//! runs with the products around it, one head at a time, layer norms that sum in vector
//! lanes, and einsums that sum over nothing as broadcast products.

use super::fold_if::{FoldedIf, fold_static_ifs};
use super::passes::Pass;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, OnceLock};
use tract_onnx::pb::type_proto::Value;
use tract_onnx::pb::{ModelProto, tensor_shape_proto::dimension};
use tract_onnx::prelude::*;

/// A model input: its name and the fixed number of channels of its `[N, C, P]` layout.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct InputSpec {
    /// The ONNX input name (e.g. `pf_features`).
    pub name: String,
    /// Channels `C` (17 features, 4 vectors, 1 mask, ...).
    pub channels: usize,
}

/// The time one node of the optimised plan took in a profiled run.
#[derive(Debug, Clone, PartialEq)]
pub struct NodeTime {
    /// The node's name (after tract's optimisation, derived from the ONNX node names).
    pub name: String,
    /// Its operator type.
    pub op: String,
    /// Seconds it took.
    pub seconds: f64,
}

/// Why a model could not be loaded or run; every message names the model file.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("ONNX model '{path}': {message}")]
pub struct OnnxError {
    /// The model file.
    pub path: PathBuf,
    /// What went wrong.
    pub message: String,
}

/// A loaded, optimised model ready to run batches of `[N, C, P]` inputs from any thread.
pub struct OnnxModel {
    path: PathBuf,
    inputs: Vec<InputSpec>,
    output: String,
    folded: Vec<FoldedIf>,
    /// Each pass with the number of places it rewrote, in the order run.
    rewrites: Vec<(Pass, usize)>,
    plan: Arc<TypedRunnableModel>,
}

impl std::fmt::Debug for OnnxModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("OnnxModel")
            .field("path", &self.path)
            .field("inputs", &self.inputs)
            .field("output", &self.output)
            .field("folded", &self.folded)
            .field("rewrites", &self.rewrites)
            .finish()
    }
}

type Cache = Mutex<HashMap<PathBuf, Arc<OnnxModel>>>;

impl OnnxModel {
    /// The model at `path`, loaded on first use and shared by every module and thread of the
    /// process that asks for the same file.
    pub fn shared(path: &Path) -> Result<Arc<OnnxModel>, OnnxError> {
        static CACHE: OnceLock<Cache> = OnceLock::new();
        let key =
            std::fs::canonicalize(path).map_err(|e| err(path, format!("cannot open: {e}")))?;
        let cache = CACHE.get_or_init(Default::default);
        // Loading holds the lock so that two modules asking at once load the file once.
        let mut map = cache
            .lock()
            .map_err(|_| err(path, "model cache poisoned by an earlier panic"))?;
        if let Some(m) = map.get(&key) {
            return Ok(m.clone());
        }
        let model = Arc::new(OnnxModel::load(path)?);
        map.insert(key, model.clone());
        Ok(model)
    }

    /// Loads and optimises the model at `path` (not cached; see [`OnnxModel::shared`]).
    pub fn load(path: &Path) -> Result<OnnxModel, OnnxError> {
        let bytes = std::fs::read(path).map_err(|e| err(path, format!("cannot read: {e}")))?;
        let onnx = tract_onnx::onnx();
        let mut proto = onnx
            .proto_model_for_read(&mut bytes.as_slice())
            .map_err(|e| err(path, format!("not a valid ONNX protobuf: {e}")))?;
        let folded = fold_static_ifs(&mut proto).map_err(|e| err(path, e))?;
        let (inputs, output) = signature(&proto).map_err(|e| err(path, e))?;
        let cannot = |e: TractError| err(path, format!("tract cannot load it: {e:#}"));
        let mut typed = onnx
            .model_for_proto_model(&proto)
            .and_then(|m| m.into_typed())
            .and_then(|m| m.into_decluttered())
            .map_err(cannot)?;
        let rewrites = Pass::ALL
            .into_iter()
            .map(|pass| Ok((pass, pass.run(&mut typed).map_err(cannot)?)))
            .collect::<Result<Vec<_>, OnnxError>>()?;
        let typed = typed.into_optimized().map_err(cannot)?;
        let plan = typed
            .into_runnable()
            .map_err(|e| err(path, format!("tract cannot plan it: {e:#}")))?;
        Ok(OnnxModel {
            path: path.to_path_buf(),
            inputs,
            output,
            folded,
            rewrites,
            plan,
        })
    }

    /// The file it was loaded from.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Its inputs, in the order [`OnnxModel::run`] takes them.
    pub fn inputs(&self) -> &[InputSpec] {
        &self.inputs
    }

    /// The name of the output that [`OnnxModel::run`] returns.
    pub fn output_name(&self) -> &str {
        &self.output
    }

    /// The `If` nodes the loader folded.
    pub fn folded_ifs(&self) -> &[FoldedIf] {
        &self.folded
    }

    /// How many places `pass` rewrote.
    pub fn rewritten(&self, pass: Pass) -> usize {
        self.rewrites
            .iter()
            .find(|(p, _)| *p == pass)
            .map_or(0, |(_, n)| *n)
    }

    /// Checks that the inputs are exactly `expected` (name, channels), in order.
    pub fn expect_inputs(&self, expected: &[(&str, usize)]) -> Result<(), OnnxError> {
        let found: Vec<(&str, usize)> = self
            .inputs
            .iter()
            .map(|i| (i.name.as_str(), i.channels))
            .collect();
        if found != expected {
            return Err(self.error(format!(
                "inputs are {}, expected {}",
                describe(&found),
                describe(expected)
            )));
        }
        Ok(())
    }

    /// Runs one batch: `data[k]` is input `k` as `[n, C_k, p]` row-major; returns the first
    /// output as `n` rows of equal length.
    pub fn run(&self, n: usize, p: usize, data: Vec<Vec<f32>>) -> Result<Vec<Vec<f32>>, OnnxError> {
        let tensors = self.tensors(n, p, data)?;
        let out = self
            .plan
            .run(tensors)
            .map_err(|e| self.error(format!("inference failed for batch {n} x {p}: {e:#}")))?;
        self.rows(n, &out)
    }

    /// Runs one batch like [`OnnxModel::run`] and returns the seconds spent per operator
    /// type, the most expensive first (tract's per-node timing, for tuning).
    pub fn profile(
        &self,
        n: usize,
        p: usize,
        data: Vec<Vec<f32>>,
    ) -> Result<Vec<(String, f64)>, OnnxError> {
        let mut times: HashMap<String, f64> = HashMap::new();
        for node in self.profile_nodes(n, p, data)? {
            *times.entry(node.op).or_default() += node.seconds;
        }
        let mut sorted: Vec<(String, f64)> = times.into_iter().collect();
        sorted.sort_by(|a, b| b.1.total_cmp(&a.1));
        Ok(sorted)
    }

    /// Runs one batch like [`OnnxModel::run`] and returns the time of every node of the
    /// optimised plan, the most expensive first.
    pub fn profile_nodes(
        &self,
        n: usize,
        p: usize,
        data: Vec<Vec<f32>>,
    ) -> Result<Vec<NodeTime>, OnnxError> {
        let tensors = self.tensors(n, p, data)?;
        let mut state = self
            .plan
            .spawn()
            .map_err(|e| self.error(format!("cannot start a run: {e:#}")))?;
        let mut nodes: Vec<NodeTime> = Vec::new();
        state
            .run_plan_with_eval(tensors, |ctx, op_state, node, input| {
                let start = std::time::Instant::now();
                let out = tract_onnx::tract_core::plan::eval(ctx, op_state, node, input);
                nodes.push(NodeTime {
                    name: node.name.clone(),
                    op: node.op().name().to_string(),
                    seconds: start.elapsed().as_secs_f64(),
                });
                out
            })
            .map_err(|e| self.error(format!("inference failed for batch {n} x {p}: {e:#}")))?;
        nodes.sort_by(|a, b| b.seconds.total_cmp(&a.seconds));
        Ok(nodes)
    }

    /// The input tensors of a batch, checked against the model's channels.
    fn tensors(&self, n: usize, p: usize, data: Vec<Vec<f32>>) -> Result<TVec<TValue>, OnnxError> {
        if data.len() != self.inputs.len() {
            return Err(self.error(format!(
                "{} inputs given, the model has {}",
                data.len(),
                self.inputs.len()
            )));
        }
        let mut tensors: TVec<TValue> = tvec![];
        for (spec, values) in self.inputs.iter().zip(data) {
            let shape = [n, spec.channels, p];
            let t = Tensor::from_shape(&shape, &values)
                .map_err(|e| self.error(format!("input '{}' {shape:?}: {e}", spec.name)))?;
            tensors.push(t.into_tvalue());
        }
        Ok(tensors)
    }

    /// The first output as `n` rows.
    fn rows(&self, n: usize, out: &[TValue]) -> Result<Vec<Vec<f32>>, OnnxError> {
        let first = out
            .first()
            .ok_or_else(|| self.error("the model returned no output"))?;
        let view = first
            .to_plain_array_view::<f32>()
            .map_err(|e| self.error(format!("output '{}' is not f32: {e}", self.output)))?;
        let values: Vec<f32> = view.iter().copied().collect();
        if n == 0 || values.is_empty() || values.len() % n != 0 || view.shape().first() != Some(&n)
        {
            return Err(self.error(format!(
                "output '{}' has shape {:?}, expected [{n}, ...]",
                self.output,
                view.shape()
            )));
        }
        let row = values.len() / n;
        Ok(values.chunks(row).map(<[f32]>::to_vec).collect())
    }

    fn error(&self, message: impl Into<String>) -> OnnxError {
        err(&self.path, message)
    }
}

fn err(path: &Path, message: impl Into<String>) -> OnnxError {
    OnnxError {
        path: path.to_path_buf(),
        message: message.into(),
    }
}

fn describe(inputs: &[(&str, usize)]) -> String {
    let parts: Vec<String> = inputs
        .iter()
        .map(|(n, c)| format!("{n} [N, {c}, P]"))
        .collect();
    parts.join(", ")
}

/// The `[N, C, P]` inputs (initializers excluded) and the first output's name.
fn signature(proto: &ModelProto) -> Result<(Vec<InputSpec>, String), String> {
    let graph = proto.graph.as_ref().ok_or("the file holds no graph")?;
    let initialized: std::collections::HashSet<&str> =
        graph.initializer.iter().map(|t| t.name.as_str()).collect();
    let mut inputs = Vec::new();
    for input in graph
        .input
        .iter()
        .filter(|i| !initialized.contains(i.name.as_str()))
    {
        let dims: Vec<Option<i64>> = match input.r#type.as_ref().and_then(|t| t.value.as_ref()) {
            Some(Value::TensorType(t)) => t
                .shape
                .as_ref()
                .map(|s| {
                    s.dim
                        .iter()
                        .map(|d| match d.value {
                            Some(dimension::Value::DimValue(v)) => Some(v),
                            _ => None,
                        })
                        .collect()
                })
                .unwrap_or_default(),
            None => Vec::new(),
        };
        let channels = match dims.as_slice() {
            [_, Some(c), _] if *c > 0 => *c as usize,
            _ => {
                return Err(format!(
                    "input '{}' has shape {dims:?}; the runner needs [N, C, P] with a fixed C",
                    input.name
                ));
            }
        };
        inputs.push(InputSpec {
            name: input.name.clone(),
            channels,
        });
    }
    let output = graph
        .output
        .first()
        .map(|o| o.name.clone())
        .ok_or("the graph has no output")?;
    Ok((inputs, output))
}
