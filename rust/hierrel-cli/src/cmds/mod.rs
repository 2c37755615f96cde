//! The subcommands, one module per command group; each owns its clap arguments
//! and a `run` that `main` dispatches to.

pub mod curves;
pub mod data;
pub mod eval;
pub mod export;
pub mod features;
pub mod generate;
pub mod library;
pub mod model;
pub mod render;
pub mod schema;
pub mod serve;
pub mod train;
pub mod triplets;
