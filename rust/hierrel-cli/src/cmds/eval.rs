//! `hierrel eval`: generated rooms scored against a reference set with every metric
//! of the paper.

use crate::common::{device, progress, set_threads, BackboneChoice, SplitChoice};
use anyhow::{bail, Context, Result};
use clap::Args;
use hierrel_eval::report::{self, EvalOptions};
use hierrel_scene::io as sio;
use std::path::PathBuf;

/// The arguments of `hierrel eval`.
#[derive(Args)]
pub struct EvalArgs {
    /// Generated rooms: a scene file, scene-set file or folder.
    #[arg(long)]
    generated: PathBuf,
    /// Reference rooms (a data set); its non-test rooms unless --reference-split says otherwise.
    #[arg(long)]
    reference: PathBuf,
    /// Which reference rooms.
    #[arg(long, value_enum, default_value = "train")]
    reference_split: SplitChoice,
    /// Report R_out (floor-conditioned generation).
    #[arg(long)]
    floor_conditioned: bool,
    /// Output folder: metrics.json, metrics.md, kde.png, angles.png, sheet.png, side_by_side.png.
    #[arg(long)]
    out: PathBuf,
    #[command(flatten)]
    backbone: BackboneChoice,
    /// Only the geometric metrics (no renders or backbone).
    #[arg(long)]
    geometric_only: bool,
    #[arg(long, default_value_t = 10)]
    sca_runs: usize,
    #[arg(long, default_value_t = 100)]
    kid_subsets: usize,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Use the CPU even when a GPU is visible.
    #[arg(long)]
    cpu: bool,
    /// libtorch threads [default: the cores not busy at start, from the load average].
    #[arg(long)]
    threads: Option<usize>,
    /// Do not cache the reference features (in <reference>/.hierrel-cache/).
    #[arg(long)]
    no_cache: bool,
}

/// The settle step's displacement from `settle.json` beside the generated rooms.
fn settle_summary(generated: &std::path::Path) -> Result<Option<hierrel_scene::settle::SettleSummary>> {
    let f = if generated.is_dir() {
        generated.join(sio::SETTLE_REPORT_FILE)
    } else {
        generated.with_file_name(sio::SETTLE_REPORT_FILE)
    };
    if !f.is_file() {
        return Ok(None);
    }
    let text = std::fs::read_to_string(&f).with_context(|| format!("reading {}", f.display()))?;
    let summary = serde_json::from_str(&text).map_err(|e| {
        anyhow::anyhow!("{}: expected a settle report (mean_moved_m, max_moved_m, unresolved_rooms): {e}", f.display())
    })?;
    Ok(Some(summary))
}

/// Scores the generated rooms against the reference rooms and writes the report.
pub fn run(a: EvalArgs) -> Result<()> {
    let generated = sio::load_scenes(&a.generated)?;
    let all_ref = hierrel_data::DataSource::Folder(a.reference.clone()).load()?.scenes;
    let reference: Vec<_> = all_ref.iter().filter(|s| a.reference_split.keeps(s.split)).cloned().collect();
    if generated.is_empty() {
        bail!("{}: no generated rooms", a.generated.display());
    }
    if reference.is_empty() {
        bail!("{}: no reference rooms in split '{}'", a.reference.display(), a.reference_split.name());
    }
    let room = reference[0].room_type;
    if let Some(s) = generated.iter().find(|s| s.room_type != room) {
        bail!("{}: room '{}' is a {}, the reference rooms are {room}", a.generated.display(), s.id, s.room_type);
    }
    set_threads(a.threads)?;
    let dev = device(a.cpu);
    let backbone = if a.geometric_only { None } else { Some(a.backbone.open(dev)?) };
    let opts = EvalOptions {
        floor_conditioned: a.floor_conditioned,
        sca_runs: a.sca_runs,
        kid_subsets: a.kid_subsets,
        seed: a.seed,
        device: dev,
        geometric_only: a.geometric_only,
        feature_cache: (!a.no_cache).then(|| {
            let dir = if a.reference.is_dir() {
                a.reference.clone()
            } else {
                a.reference.parent().unwrap_or(std::path::Path::new(".")).to_path_buf()
            };
            dir.join(".hierrel-cache")
        }),
        ..Default::default()
    };
    let pb = progress(1, "features");
    let (mut r, d) = report::evaluate(&generated, &reference, backbone.as_ref(), &opts, |stage, done, total| {
        pb.set_message(stage.to_string());
        pb.set_length(total as u64);
        pb.set_position(done as u64);
    })?;
    pb.finish_and_clear();
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    r.settle = settle_summary(&a.generated)?;
    report::write(&a.out, &r, &d, &generated, &reference)?;
    // Side by side: a floor-conditioned room beside the data room of its floor (any
    // split: the floors are usually held-out test rooms), else the reference rooms in order.
    let partners: Vec<&hierrel_scene::Scene> = generated
        .iter()
        .enumerate()
        .map(|(i, g)| {
            a.floor_conditioned
                .then(|| all_ref.iter().find(|s| s.floor == g.floor))
                .flatten()
                .unwrap_or(&reference[i % reference.len()])
        })
        .collect();
    report::write_side_by_side(&a.out, &generated, &partners, a.floor_conditioned)?;
    print!("{}", report::markdown(&r));
    println!("-> {}", a.out.display());
    Ok(())
}
