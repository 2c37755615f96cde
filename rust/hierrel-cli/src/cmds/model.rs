//! `hierrel model`: trained models (inspect, pack a training run for shipping,
//! quality-against-compute curves).

use super::curves;
use anyhow::{bail, Context, Result};
use clap::Subcommand;
use hierrel_model::model::{resolve_model, LayoutModel, ModelCard, CARD_FILE};
use hierrel_model::train::{
    log_up_to, validation_up_to, write_curve, TrainConfig, Validation, ValidationLog, CONFIG_FILE, CURVE_FILE,
    LOG_FILE, TIME_QUARTERS, VALIDATION_FILE,
};
use hierrel_scene::io as sio;
use std::path::PathBuf;

/// The subcommands of `hierrel model`.
#[derive(Subcommand)]
pub enum ModelCmd {
    /// Print a model's card: room, classes, size, training.
    Info { model: String },
    /// Copy a training run's final checkpoint into a model folder (float16 weights,
    /// card, config, log and loss curve), as the shipped models are made.
    Pack {
        run: PathBuf,
        #[arg(long)]
        out: PathBuf,
        /// Keep float32 weights.
        #[arg(long)]
        full: bool,
        /// The packed model's name (its card's `name`, which prefixes the ids of the
        /// rooms it generates) [default: the run's name].
        #[arg(long)]
        name: Option<String>,
    },
    /// Measure a floor-conditioned model's wall classes and their gaps from its
    /// training data (its non-test rooms) into its card (`walls`, for the sampler's
    /// wall snap), as training does: for a model trained before training wrote them.
    Walls {
        /// The model folder (its `model.json` is rewritten, atomically; the weights stay).
        model: PathBuf,
        /// The data set the model was trained on (a folder holding `scenes.json`).
        #[arg(long)]
        data: PathBuf,
    },
    /// The diffusion loss of models on their held-out (test) rooms and on as many of
    /// their training rooms, at fixed times and noise (the probes `train.validate_every`
    /// logs during training): one line per model, the gap between the two says how
    /// much a model has learnt its training rooms rather than the distribution.
    Loss {
        /// Model folders, run folders or snapshot folders (`snapshots/step-NNNNNNN`).
        #[arg(required = true)]
        models: Vec<String>,
        /// The data set the models were trained on, when their training configuration
        /// names a relative `data.dataset` [default: the configuration's data source].
        #[arg(long)]
        data: Option<PathBuf>,
        /// Print one JSON object per model instead of a table.
        #[arg(long)]
        json: bool,
        /// Also split both losses by quarter of the diffusion schedule (the clean end
        /// first): where in the denoising the gap lies.
        #[arg(long)]
        by_time: bool,
    },
    /// Quality against compute for training runs: each run's scored snapshots
    /// (`<run>/eval/step-NNNNNNN/s<seed>/metrics.json`, from examples/study.sh) against
    /// training hours and samples seen, as PNG plots and a markdown table.
    Curves {
        /// Run folders.
        #[arg(required = true)]
        runs: Vec<PathBuf>,
        #[arg(long)]
        out: PathBuf,
    },
}

/// A card's wall classes with their gaps, for printing.
fn wall_list(walls: &std::collections::BTreeMap<String, f32>) -> String {
    walls.iter().map(|(c, g)| format!("{c} {g:.3} m")).collect::<Vec<_>>().join(", ")
}

/// Runs a `hierrel model` subcommand.
pub fn run(c: ModelCmd) -> Result<()> {
    match c {
        ModelCmd::Info { model } => {
            let dir = resolve_model(&model)?;
            let m = LayoutModel::load(&dir, tch::Device::Cpu)?;
            let c = &m.card;
            println!("{} ({})", c.name, dir.display());
            println!("  room: {}, {} classes, {} slots × {} numbers", c.room_type, c.classes.len(), c.slots, c.dim);
            println!(
                "  network: {} parameters, preset {}, {}-prediction, {}",
                c.parameters,
                c.model.preset,
                c.model.prediction,
                if m.floor_conditioned() { "floor-conditioned" } else { "unconditional" }
            );
            if c.warm_starts.is_empty() {
                println!("  trained: {} steps", c.step);
            } else {
                let from: Vec<String> =
                    c.warm_starts.iter().map(|w| format!("{} ({} steps)", w.name, w.steps)).collect();
                println!(
                    "  trained: {} steps, {} in all (warm-started from {})",
                    c.step,
                    c.total_steps(),
                    from.join(", then ")
                );
            }
            println!("  features: {:?}", c.feature_source);
            if !c.walls.is_empty() {
                println!("  wall classes (snap): {}", wall_list(&c.walls));
            }
        }
        ModelCmd::Curves { runs, out } => curves::run(&runs, &out)?,
        ModelCmd::Walls { model, data } => {
            let path = model.join(CARD_FILE);
            let mut card = ModelCard::load(&path)?;
            if !card.model.floor_conditioned {
                bail!("{}: field 'model.floor_conditioned': the wall snap is for floor-conditioned models; this one is unconditional", path.display());
            }
            let rooms = hierrel_data::DataSource::Folder(data.clone()).training_rooms(card.room_type)?;
            card.walls = hierrel_scene::metrics::wall_gaps(&rooms);
            if card.walls.is_empty() {
                bail!(
                    "{}: no class of its {} rooms stands against a wall in most of them: nothing to snap",
                    data.display(),
                    rooms.len()
                );
            }
            let text = serde_json::to_string_pretty(&card)?;
            // The card as it would be loaded: a measure it refuses is not written.
            ModelCard::from_json(&path, &text)?;
            sio::atomic_write(&path, text.as_bytes())?;
            println!(
                "{}: {} wall classes from {} rooms: {}",
                path.display(),
                card.walls.len(),
                rooms.len(),
                wall_list(&card.walls)
            );
        }
        ModelCmd::Loss { models, data, json, by_time } => {
            if !json {
                println!("{:<56} {:>8} {:>10} {:>10} {:>7}", "model", "step", "held-out", "training", "gap");
            }
            for name in models {
                let dir = resolve_model(&name)?;
                let m = LayoutModel::load(&dir, tch::Device::Cpu)?;
                let card = dir.join(CARD_FILE);
                let mut cfg = TrainConfig::from_toml(&card, &m.card.training)
                    .with_context(|| format!("{}: field 'training'", card.display()))?;
                if let Some(d) = &data {
                    cfg.data.dataset = Some(std::path::absolute(d).with_context(|| format!("--data {}", d.display()))?);
                }
                let v = Validation::of_config(&m, &cfg, &dir)?;
                let r = v.measure(&m, &cfg.train, m.card.step);
                let steps = m.schedule.steps();
                let quarters: Vec<(String, ValidationLog)> = if by_time {
                    v.measure_by_quarter(&m, &cfg.train)
                        .into_iter()
                        .enumerate()
                        .map(|(q, (held_out, training))| {
                            let band = format!("t {}-{}", q * steps / TIME_QUARTERS, (q + 1) * steps / TIME_QUARTERS);
                            (band, ValidationLog { step: r.step, held_out, training })
                        })
                        .collect()
                } else {
                    Vec::new()
                };
                if json {
                    let mut o = serde_json::json!({"model": name, "step": r.step, "held_out": r.held_out, "training": r.training, "gap": r.gap()});
                    if by_time {
                        o["by_time"] = quarters
                            .iter()
                            .map(|(band, q)| serde_json::json!({"t": band, "held_out": q.held_out, "training": q.training, "gap": q.gap()}))
                            .collect();
                    }
                    println!("{o}");
                } else {
                    let line = |label: &str, r: &ValidationLog| {
                        println!(
                            "{:<56} {:>8} {:>10.6} {:>10.6} {:>+6.1}%",
                            label,
                            r.step,
                            r.held_out,
                            r.training,
                            100.0 * r.gap()
                        )
                    };
                    line(&name, &r);
                    for (band, q) in &quarters {
                        line(&format!("  {band}"), q);
                    }
                }
            }
        }
        ModelCmd::Pack { run, out, full, name } => {
            let mut m = LayoutModel::load(&run, tch::Device::Cpu)?;
            if let Some(n) = name {
                if n.trim().is_empty() {
                    bail!("--name: expected a model name, found an empty one");
                }
                m.card.name = n;
            }
            m.save(&out, !full)?;
            let copy = |f: &str| -> Result<()> {
                let src = run.join(f);
                if src.is_file() {
                    let bytes = std::fs::read(&src).with_context(|| format!("reading {}", src.display()))?;
                    sio::atomic_write(&out.join(f), &bytes)?;
                }
                Ok(())
            };
            copy(CONFIG_FILE)?;
            // The log up to the packed checkpoint: the steps a killed run logged after its
            // last checkpoint are not in the weights (a resume drops them too); the loss
            // curve is drawn from that log, so both end at the packed step.
            let log = run.join(LOG_FILE);
            let val = run.join(VALIDATION_FILE);
            if val.is_file() {
                sio::atomic_write(&out.join(VALIDATION_FILE), validation_up_to(&val, m.card.step)?.as_bytes())?;
            }
            if log.is_file() {
                sio::atomic_write(&out.join(LOG_FILE), log_up_to(&log, m.card.step)?.as_bytes())?;
                write_curve(&out, &m.card.name)?;
            } else {
                copy(CURVE_FILE)?;
            }
            println!("{} (step {}) -> {} ({})", m.card.name, m.card.step, out.display(), out.join(CARD_FILE).display());
        }
    }
    Ok(())
}
