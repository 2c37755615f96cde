//! `hierrel library`: furniture mesh libraries.

use crate::common::LibraryChoice;
use anyhow::Result;
use clap::Subcommand;
use std::path::PathBuf;

/// The subcommands of `hierrel library`.
#[derive(Subcommand)]
pub enum LibraryCmd {
    /// Write the procedural library (models/*.glb + index.json).
    Build {
        #[arg(long, default_value = "assets/library")]
        out: PathBuf,
    },
    /// List a library's models per class.
    Info {
        #[command(flatten)]
        lib: LibraryChoice,
    },
}

/// Runs a `hierrel library` subcommand.
pub fn run(c: LibraryCmd) -> Result<()> {
    match c {
        LibraryCmd::Build { out } => {
            let t = std::time::Instant::now();
            let index = hierrel_mesh::library::build_procedural(&out).map_err(anyhow::Error::msg)?;
            println!("{} models -> {} ({:.2} s)", index.models.len(), out.display(), t.elapsed().as_secs_f64());
        }
        LibraryCmd::Info { lib } => {
            let lib = lib.open()?;
            println!("{}: {} models", lib.name, lib.models.len());
            for c in hierrel_scene::classes::all_classes() {
                let ids: Vec<&str> = lib.class_models(c).iter().map(|&i| lib.models[i].model_id.as_str()).collect();
                println!("  {c:20} {:3}  {}", ids.len(), ids.join(" "));
            }
        }
    }
    Ok(())
}
