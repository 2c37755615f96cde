//! The `hierrel` command line: the top-level parser, dispatching each subcommand to
//! its module under [`cmds`]; helpers the commands share live in [`common`].

use anyhow::Result;
use clap::{Parser, Subcommand};

mod cmds;
mod common;

#[derive(Parser)]
#[command(
    name = "hierrel",
    version,
    about = "Furnished indoor rooms from a layout diffusion model with hierarchical relationship triplets"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Data sets: synthesise, import, export, statistics.
    #[command(subcommand)]
    Data(cmds::data::DataCmd),
    /// Top-down renders of scenes.
    #[command(subcommand)]
    Render(cmds::render::RenderCmd),
    /// Hierarchical relationship triplets: draw one room's, or `stats` / `extract` a data set's.
    Triplets(cmds::triplets::TripletsArgs),
    /// Furniture mesh libraries.
    #[command(subcommand)]
    Library(cmds::library::LibraryCmd),
    /// Train a layout diffusion model from a TOML configuration.
    Train(cmds::train::TrainArgs),
    /// Generate rooms with a trained model (unconditional, floor-conditioned,
    /// rearrangement with --objects, completion with --keep).
    Generate(cmds::generate::GenerateArgs),
    /// The persistent engine: generation requests as JSON lines on stdin, answers on
    /// stdout, models kept loaded (docs/serve.md).
    Serve(cmds::serve::ServeArgs),
    /// JSON Schemas of the files hierrel reads: `schema request` (a generation request).
    Schema(cmds::schema::SchemaArgs),
    /// Score generated rooms against a reference set with every metric of the paper.
    Eval(cmds::eval::EvalArgs),
    /// Backbone features of PNG images (as used by FID/KID/SCA), to a .npy file.
    Features(cmds::features::FeaturesArgs),
    /// Trained models: inspect, pack a training run for shipping.
    #[command(subcommand)]
    Model(cmds::model::ModelCmd),
    /// Write a room as glTF 2.0 binary (.glb) with retrieved furniture meshes.
    Export(cmds::export::ExportArgs),
}

fn main() {
    if let Err(e) = run(Cli::parse()) {
        eprintln!("error: {}", common::error_report(&e));
        std::process::exit(1);
    }
}

/// Runs the subcommand in its module.
fn run(cli: Cli) -> Result<()> {
    match cli.cmd {
        Cmd::Data(c) => cmds::data::run(c),
        Cmd::Render(c) => cmds::render::run(c),
        Cmd::Triplets(a) => cmds::triplets::run(a),
        Cmd::Library(c) => cmds::library::run(c),
        Cmd::Train(a) => cmds::train::run(a),
        Cmd::Generate(a) => cmds::generate::run(a),
        Cmd::Serve(a) => cmds::serve::run(a),
        Cmd::Schema(a) => cmds::schema::run(a),
        Cmd::Eval(a) => cmds::eval::run(a),
        Cmd::Features(a) => cmds::features::run(a),
        Cmd::Model(c) => cmds::model::run(c),
        Cmd::Export(a) => cmds::export::run(a),
    }
}
