//! `hierrel train`: train a layout diffusion model from a TOML configuration.

use crate::common::device;
use anyhow::Result;
use clap::Args;
use hierrel_model::train::{Trainer, CURVE_FILE, LOG_FILE};
use hierrel_scene::io as sio;
use indicatif::{ProgressBar, ProgressStyle};
use std::path::{Path, PathBuf};

/// The arguments of `hierrel train`.
#[derive(Args)]
pub struct TrainArgs {
    /// The TOML training configuration.
    #[arg(long)]
    config: PathBuf,
    /// The run folder (default: out/train/<name>).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Continue the checkpoint in the run folder.
    #[arg(long)]
    resume: bool,
    /// Train on CPU even when a GPU is visible.
    #[arg(long)]
    cpu: bool,
    /// Only check the configuration (parse and validate) and exit.
    #[arg(long)]
    check: bool,
}

/// Checks the configuration (`--check`), or trains the run in its folder.
pub fn run(a: TrainArgs) -> Result<()> {
    let cfg = hierrel_model::train::TrainConfig::load(&a.config)?;
    if a.check {
        for w in hierrel_model::train::check_sources(&cfg, a.config.parent().unwrap_or(Path::new(".")))? {
            eprintln!("warning: {w}");
        }
        let l = &cfg.losses;
        println!(
            "{}: ok ({} {}, {} steps at batch {}, losses O2R {} O2O {} C2C {} form {:?} iou {:?}, O2O {:?})",
            a.config.display(),
            cfg.name,
            cfg.data.room,
            cfg.train.steps,
            cfg.train.batch,
            l.o2r,
            l.o2o,
            l.c2c,
            l.form,
            l.iou,
            cfg.triplets.o2o
        );
        return Ok(());
    }
    let dir = a.out.unwrap_or_else(|| PathBuf::from("out/train").join(&cfg.name));
    let dev = device(a.cpu);
    let _lock = sio::FolderLock::acquire(&dir, "train")?;
    let mut tr = Trainer::open(&a.config, &dir, a.resume, dev)?;
    let total = tr.cfg.train.steps;
    let turns = if tr.cfg.data.rotations { 4 } else { 1 };
    let mirrors = if tr.cfg.data.mirrors { 2 } else { 1 };
    println!(
        "{}: {} {} rooms ×{} rotations{} = {} entries, {} parameters, {:?}, {} threads, run folder {}",
        tr.cfg.name,
        tr.entries() / turns / mirrors,
        tr.cfg.data.room,
        turns,
        if mirrors == 2 { " ×2 mirrors" } else { "" },
        tr.entries(),
        tr.model.card.parameters,
        dev,
        tch::get_num_threads(),
        dir.display()
    );
    if tr.step > 0 {
        println!("resuming at step {}", tr.step);
    }
    let pb = ProgressBar::new(total);
    pb.set_style(
        ProgressStyle::with_template("train [{bar:40}] {pos}/{len} {msg} eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    pb.set_position(tr.step);
    let mut rate = 0.0f64;
    tr.run(|r| {
        rate = if rate == 0.0 { r.seconds } else { 0.95 * rate + 0.05 * r.seconds };
        pb.set_position(r.step);
        if r.skipped {
            pb.println(format!("step {}: loss {:.4} is a spike (train.skip_loss_spikes): not applied", r.step, r.loss));
        }
        pb.set_message(format!("loss {:.4} (diff {:.4}) {:.2} steps/s", r.loss, r.diffusion, 1.0 / rate.max(1e-9)));
    })?;
    pb.finish_and_clear();
    let last = hierrel_model::train::read_log(&dir.join(LOG_FILE))?;
    let tail: Vec<_> = last.iter().rev().take(100).collect();
    let mean = tail.iter().map(|r| r.diffusion).sum::<f64>() / tail.len().max(1) as f64;
    let spikes = last.iter().filter(|r| r.skipped).count();
    println!(
        "done: {} steps{}, mean diffusion loss of the last {} steps {:.4}; checkpoint {}, curve {}",
        tr.step,
        if spikes > 0 { format!(" ({spikes} skipped as loss spikes)") } else { String::new() },
        tail.len(),
        mean,
        dir.join("checkpoint").display(),
        dir.join(CURVE_FILE).display()
    );
    Ok(())
}
