//! # hierrel-config
//!
//! What hierrel's model folders and training runs hold as files, parsed and checked
//! without libtorch (so the fuzz targets, the Python package and quick tools can read
//! them):
//!
//! * [`train::TrainConfig`]: a training configuration (TOML), with the data, model,
//!   optimisation, loss ([`losses`]), triplet and guidance ([`guidance`]) tables;
//! * [`model::ModelCard`]: `model.json`, with the architecture ([`model::ModelConfig`],
//!   [`denoiser::DenoiserConfig`]) and what the card's version means
//!   ([`model::Encoding`]);
//! * [`safetensors`]: the header of a `.safetensors` weights file, checked against the
//!   file's length before libtorch reads it.
//!
//! Every error names the file and the field, and says what was expected.

pub mod denoiser;
mod error;
pub mod guidance;
pub mod losses;
pub mod model;
pub mod request;
pub mod safetensors;
pub mod train;

pub use error::ConfigError;
use error::{from_json_value, parse_json, read_text};
