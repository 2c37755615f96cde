//! `hierrel export`: rooms as glTF 2.0 binary (.glb) with retrieved furniture meshes.

use crate::common::{progress, room_at, LibraryChoice};
use anyhow::{anyhow, Result};
use hierrel_scene::io as sio;
use std::path::PathBuf;

/// The arguments of `hierrel export`.
#[derive(clap::Args)]
pub struct ExportArgs {
    /// A scene file, scene-set file or data-set folder.
    scene: PathBuf,
    /// The .glb to write (for one room), or a folder (with --all).
    #[arg(long)]
    out: PathBuf,
    /// Which room of a set.
    #[arg(long, default_value_t = 0)]
    index: usize,
    /// Export every room of the input into the --out folder.
    #[arg(long)]
    all: bool,
    #[command(flatten)]
    lib: LibraryChoice,
    /// Retrieval: feature, size or feature-size.
    #[arg(long, default_value = "feature")]
    retrieval: hierrel_mesh::RetrievalMode,
}

/// Writes the room `--index` (or every room, with `--all`) as .glb.
pub fn run(a: ExportArgs) -> Result<()> {
    let ExportArgs { scene, out, index, all, lib, retrieval } = a;
    let lib = lib.open()?;
    let scenes = sio::load_scenes(&scene)?;
    let chosen: Vec<&hierrel_scene::Scene> =
        if all { scenes.iter().collect() } else { vec![room_at(&scenes, index, &scene)?] };
    let stems =
        sio::file_stems(chosen.iter().map(|s| s.id.as_str())).map_err(|e| anyhow!("{}: {e}", scene.display()))?;
    let pb = progress(chosen.len(), "export");
    for (s, stem) in chosen.iter().zip(&stems) {
        let (bytes, report) = hierrel_mesh::export::export_glb(s, &lib, retrieval);
        for w in &report.warnings {
            pb.suspend(|| eprintln!("warning: {}: {w}", s.id));
        }
        let path = if all { out.join(format!("{stem}.glb")) } else { out.clone() };
        sio::atomic_write(&path, &bytes)?;
        pb.inc(1);
        if !all {
            pb.suspend(|| {
                println!("{}: {} objects -> {} ({} bytes)", s.id, s.objects.len(), path.display(), bytes.len())
            });
        }
    }
    pb.finish_and_clear();
    if all {
        println!("{} rooms -> {}", chosen.len(), out.display());
    }
    Ok(())
}
