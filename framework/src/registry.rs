//! The registry: module type name → constructor and parameter schema.

use crate::error::{ModuleError, did_you_mean};
use crate::module::{
    BuildContext, Configurable, DynAnalyzer, Filter, ModuleKind, Output, Producer, Source,
};
use crate::params::{self, ParamDoc};
use schemars::Schema;
use std::sync::Arc;

/// A built module, of whichever kind.
pub(crate) enum Built {
    Source(Box<dyn Source>),
    Producer(Arc<dyn Producer>),
    Filter(Arc<dyn Filter>),
    Analyzer(Arc<dyn DynAnalyzer>),
    Output(Box<dyn Output>),
}

/// Why a module could not be built: parameter problems or the module's own refusal.
pub(crate) type BuildErrors = Vec<String>;

type BuildFn = fn(&toml::Table, &BuildContext) -> Result<Built, BuildErrors>;

/// One registered module type.
pub struct ModuleType {
    /// Name used in configs.
    pub name: &'static str,
    /// What kind of module it is.
    pub kind: ModuleKind,
    /// One line on what it does.
    pub summary: &'static str,
    schema: fn() -> Schema,
    build: BuildFn,
}

impl ModuleType {
    /// Its parameters, documented.
    pub fn params(&self) -> Vec<ParamDoc> {
        params::describe_schema(&(self.schema)())
    }

    /// The parameters that are input paths (marked [`crate::anchors::PATH_MARK`] in the
    /// schema), which the job builder resolves before the module sees them.
    pub fn path_params(&self) -> Vec<String> {
        params::path_keys(&(self.schema)())
    }

    pub(crate) fn build(
        &self,
        table: &toml::Table,
        ctx: &BuildContext,
    ) -> Result<Built, BuildErrors> {
        (self.build)(table, ctx)
    }
}

/// All module types a job can use.
#[derive(Default)]
pub struct Registry {
    types: Vec<ModuleType>,
}

fn configure<T: Configurable>(table: &toml::Table, ctx: &BuildContext) -> Result<T, BuildErrors> {
    let params = params::parse::<T::Params>(table)?;
    T::build(params, ctx).map_err(|e: ModuleError| vec![e.to_string()])
}

fn schema_of<T: Configurable>() -> Schema {
    schemars::schema_for!(T::Params)
}

impl Registry {
    /// An empty registry.
    pub fn new() -> Self {
        Self::default()
    }

    fn add<T: Configurable>(&mut self, kind: ModuleKind, build: BuildFn) {
        self.types.push(ModuleType {
            name: T::TYPE,
            kind,
            summary: T::SUMMARY,
            schema: schema_of::<T>,
            build,
        });
    }

    /// Registers a source type.
    pub fn add_source<T: Configurable + Source + 'static>(&mut self) {
        self.add::<T>(ModuleKind::Source, |t, c| {
            configure::<T>(t, c).map(|m| Built::Source(Box::new(m)))
        });
    }

    /// Registers a producer type.
    pub fn add_producer<T: Configurable + Producer + 'static>(&mut self) {
        self.add::<T>(ModuleKind::Producer, |t, c| {
            configure::<T>(t, c).map(|m| Built::Producer(Arc::new(m)))
        });
    }

    /// Registers a filter type.
    pub fn add_filter<T: Configurable + Filter + 'static>(&mut self) {
        self.add::<T>(ModuleKind::Filter, |t, c| {
            configure::<T>(t, c).map(|m| Built::Filter(Arc::new(m)))
        });
    }

    /// Registers an analyzer type.
    pub fn add_analyzer<T: Configurable + crate::module::Analyzer + 'static>(&mut self) {
        self.add::<T>(ModuleKind::Analyzer, |t, c| {
            configure::<T>(t, c).map(|m| Built::Analyzer(Arc::new(m)))
        });
    }

    /// Registers an output type.
    pub fn add_output<T: Configurable + Output + 'static>(&mut self) {
        self.add::<T>(ModuleKind::Output, |t, c| {
            configure::<T>(t, c).map(|m| Built::Output(Box::new(m)))
        });
    }

    /// The type called `name`.
    pub fn get(&self, name: &str) -> Option<&ModuleType> {
        self.types.iter().find(|t| t.name == name)
    }

    /// "unknown module type 'X' (did you mean 'Y'?)".
    pub fn unknown_type_message(&self, name: &str) -> String {
        format!(
            "unknown module type '{name}'{}",
            did_you_mean(name, self.types.iter().map(|t| t.name))
        )
    }

    /// All types, sorted by kind then name.
    pub fn types(&self) -> Vec<&ModuleType> {
        let mut all: Vec<&ModuleType> = self.types.iter().collect();
        all.sort_by_key(|t| (t.kind as u8, t.name));
        all
    }
}
