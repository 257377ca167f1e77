//! weaver data configs for inference: the YAML reader ([`DataConfig`]), the `new_variables`
//! expression language ([`expr`]) evaluated over Arrow columns ([`Evaluator`]), the
//! standardisation and padding of each input variable ([`VarTransform`]), and the assembly of
//! one event's model inputs ([`BatchInputs`]).

pub mod config;
pub mod eval;
pub mod expr;
pub mod inputs;
pub mod transform;

pub use config::{ConfigError, DataConfig, InputGroup, Labels};
pub use eval::{Column, EvalError, Evaluator};
pub use inputs::{BatchInputs, InputError, Length, common_length};
pub use transform::{PadMode, VarTransform};
