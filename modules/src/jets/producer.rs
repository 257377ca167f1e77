//! The clustering producers `AntiKt`, `CambridgeAachen` and `Kt`: one implementation, three
//! registered types.

use super::event::{BadInput, EventJets, EventSpec};
use super::params::JetParams;
use super::products;
use hh4b_framework::arrow::array::ArrayRef;
use hh4b_framework::arrow::datatypes::{DataType, Float32Type};
use hh4b_framework::{
    BuildContext, ColumnSpec, Configurable, EventBatch, Jagged, ModuleError, Producer, ProductSpec,
    list_of,
};
use hh4b_jets::{Algorithm, JetDefinition, PseudoJet};
use rayon::prelude::*;
use std::marker::PhantomData;

/// The algorithm a producer type stands for, with its config name.
pub trait JetAlgorithm: Send + Sync + 'static {
    /// The type name in configs.
    const TYPE: &'static str;
    /// One line for `hh4b describe`.
    const SUMMARY: &'static str;
    /// The member of the generalised-kt family.
    const ALGORITHM: Algorithm;
}

/// Marker of the anti-kt algorithm.
#[derive(Debug)]
pub struct AntiKtAlgorithm;
/// Marker of the Cambridge/Aachen algorithm.
#[derive(Debug)]
pub struct CambridgeAachenAlgorithm;
/// Marker of the kt algorithm.
#[derive(Debug)]
pub struct KtAlgorithm;

impl JetAlgorithm for AntiKtAlgorithm {
    const TYPE: &'static str = "AntiKt";
    const SUMMARY: &'static str = "Anti-kt jets of the particles (E-scheme, FastJet conventions)";
    const ALGORITHM: Algorithm = Algorithm::AntiKt;
}
impl JetAlgorithm for CambridgeAachenAlgorithm {
    const TYPE: &'static str = "CambridgeAachen";
    const SUMMARY: &'static str =
        "Cambridge/Aachen jets of the particles (E-scheme, FastJet conventions)";
    const ALGORITHM: Algorithm = Algorithm::CambridgeAachen;
}
impl JetAlgorithm for KtAlgorithm {
    const TYPE: &'static str = "Kt";
    const SUMMARY: &'static str = "kt jets of the particles (E-scheme, FastJet conventions)";
    const ALGORITHM: Algorithm = Algorithm::Kt;
}

/// Clusters each event's particles into jets; products are per-jet lists (see [`products`]).
///
/// Events are clustered in parallel (rayon); each event depends only on its own particles, so
/// the products do not depend on the thread count.
#[derive(Debug)]
pub struct JetProducer<A> {
    params: JetParams,
    spec: EventSpec,
    _algorithm: PhantomData<A>,
}

/// Anti-kt jets (`type = "AntiKt"`).
pub type AntiKt = JetProducer<AntiKtAlgorithm>;
/// Cambridge/Aachen jets (`type = "CambridgeAachen"`).
pub type CambridgeAachen = JetProducer<CambridgeAachenAlgorithm>;
/// kt jets (`type = "Kt"`).
pub type Kt = JetProducer<KtAlgorithm>;

impl<A: JetAlgorithm> Configurable for JetProducer<A> {
    const TYPE: &'static str = A::TYPE;
    const SUMMARY: &'static str = A::SUMMARY;
    type Params = JetParams;

    fn build(params: JetParams, _ctx: &BuildContext) -> Result<Self, ModuleError> {
        params.validate()?;
        let definition = JetDefinition::new(A::ALGORITHM, params.radius)
            .map_err(|e| ModuleError::config(format!("radius: {e}")))?;
        let spec = EventSpec {
            definition,
            pt_min: params.pt_min,
            eta_max: params.eta_max,
            soft_drop: params.soft_drop(),
            trimming: params.trimming(),
            hadron_flavour: params.hadron_flavour,
        };
        Ok(JetProducer {
            params,
            spec,
            _algorithm: PhantomData,
        })
    }
}

impl<A: JetAlgorithm> JetProducer<A> {
    fn particle_columns(&self) -> [&str; 4] {
        let p = &self.params;
        [&p.px, &p.py, &p.pz, &p.energy]
    }
}

/// Views four `List<Float32>` columns of a batch.
fn read4<'a>(
    events: &'a EventBatch,
    names: [&str; 4],
) -> Result<[Jagged<'a, f32>; 4], ModuleError> {
    Ok([
        events.jagged::<Float32Type>(names[0])?,
        events.jagged::<Float32Type>(names[1])?,
        events.jagged::<Float32Type>(names[2])?,
        events.jagged::<Float32Type>(names[3])?,
    ])
}

/// Reads four jagged columns of one event into momenta; the columns must agree in length.
fn momenta(
    columns: &[Jagged<'_, f32>; 4],
    names: [&str; 4],
    row: usize,
) -> Result<Vec<PseudoJet>, ModuleError> {
    let [px, py, pz, e] = columns.map(|c| c.event(row));
    for (k, c) in [py, pz, e].iter().enumerate() {
        if c.len() != px.len() {
            return Err(ModuleError::event(
                row,
                format!(
                    "column '{}' has {} entries but '{}' has {}",
                    names[k + 1],
                    c.len(),
                    names[0],
                    px.len()
                ),
            ));
        }
    }
    // A particle without positive energy is a broken input (a NaN is reported by the
    // clustering, which names it as NaN or infinite).
    if let Some(i) = e.iter().position(|&x| x <= 0.0) {
        return Err(ModuleError::event(
            row,
            format!(
                "entry {i} of '{}' is {}: particles need a positive energy",
                names[3], e[i]
            ),
        ));
    }
    Ok((0..px.len())
        .map(|i| PseudoJet::new(px[i] as f64, py[i] as f64, pz[i] as f64, e[i] as f64))
        .collect())
}

impl<A: JetAlgorithm> Producer for JetProducer<A> {
    fn consumes(&self) -> Vec<ColumnSpec> {
        let list = list_of(DataType::Float32);
        let mut cols: Vec<ColumnSpec> = self
            .particle_columns()
            .iter()
            .map(|c| ColumnSpec::exact(*c, list.clone()))
            .collect();
        if self.params.hadron_flavour {
            cols.extend(
                self.params
                    .bhadron_columns()
                    .into_iter()
                    .map(|c| ColumnSpec::exact(c, list.clone())),
            );
        }
        cols
    }

    fn produces(&self) -> Vec<ProductSpec> {
        products::specs(&self.spec)
    }

    fn produce(&self, events: &EventBatch) -> Result<Vec<ArrayRef>, ModuleError> {
        let names = self.particle_columns();
        let particles = read4(events, names)?;
        let ghost_names = self.params.bhadron_columns();
        let ghost_refs = ghost_names.each_ref().map(|s| s.as_str());
        let ghosts = if self.params.hadron_flavour {
            Some(read4(events, ghost_refs)?)
        } else {
            None
        };
        let jets: Vec<EventJets> = (0..events.num_rows())
            .into_par_iter()
            .map(|row| {
                let p = momenta(&particles, names, row)?;
                let g = match &ghosts {
                    Some(g) => momenta(g, ghost_refs, row)?,
                    None => Vec::new(),
                };
                self.spec.jets(&p, &g).map_err(|e| match e {
                    BadInput::NonFinite { ghost, index } => {
                        let cols = if ghost { ghost_refs } else { names };
                        ModuleError::event(
                            row,
                            format!(
                                "entry {index} of columns {} is NaN or infinite",
                                cols.join("/")
                            ),
                        )
                    }
                    BadInput::Jets(e) => ModuleError::event(row, e),
                })
            })
            .collect::<Result<_, _>>()?;
        Ok(products::arrays(&self.spec, &jets))
    }
}
