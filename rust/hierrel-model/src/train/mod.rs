//! Training: a TOML configuration, the data (a scene folder or the built-in
//! generator), triplets extracted once per training room, and a loop of
//! `L = L_diffusion + λ_O2R·L_O2R + λ_O2O·L_O2O + λ_C2C·L_C2C (+ λ_col·L_col)` steps
//! with Adam and gradient clipping.
//!
//! A run folder holds `config.toml` (the configuration as given), `log.jsonl` (one
//! line per step), `loss.png` (the curves) and `checkpoint/` (`model.safetensors`,
//! `model.json`, `optimizer.safetensors`, and `training_weights.safetensors` when an
//! EMA is kept), and `snapshots/step-NNNNNNN/` (float16 copies of the sampling
//! model at the `train.snapshots` steps). With `train.ema_decay > 0` the model weights of a checkpoint are the
//! exponential moving average of the training weights (what sampling uses, as in
//! DDPM and DiffuScene); the raw training weights are saved beside them so a resumed
//! run continues exactly (with `train.compact_checkpoints`, the EMA and Adam's
//! moments are stored rounded, to float16 and bfloat16, and the training weights
//! exactly). Checkpoints are written to
//! `checkpoint.new/` and swapped in by renames, so a kill at any moment leaves a
//! complete checkpoint; [`Trainer::open`] with `resume` continues from it, cutting the
//! log back to the checkpoint's step so the curve continues the old one. Every step
//! draws its batch, diffusion steps and noise from a ChaCha stream seeded by the run
//! seed and the step number, so a resumed run sees the same batches as an
//! uninterrupted one.

use crate::diffusion::{NoiseSchedule, NoiseSource, Prediction};
use crate::floor::{floor_mask, out_of_floor_loss, wall_contact_loss, FloorEdges};
use crate::model::{warm_start_target_error, LayoutModel, ModelError, CARD_FILE};
use crate::relation_loss::{box_collision_loss, relation_losses, TripletBatch};
use crate::tensors::{jitter_floor_positions, RoomBatch, TensorDataset};
use hierrel_config::model::{ModelConfig, SlotPart};
use hierrel_data::dataset::{rotate_quarter, Bounds, SlotLayout};
use hierrel_data::DataSource;
use hierrel_relations::cache::TRIPLETS_FILE;
use hierrel_relations::RoomTriplets;
use hierrel_scene::io::atomic_write;
use hierrel_scene::{RoomType, Scene};
use rand::{Rng, SeedableRng};
use std::io::Write;
use std::path::{Path, PathBuf};
use tch::{Device, Kind, Tensor};

mod checkpoint;
mod log;
mod optim;
mod validation;

use log::truncate_log;
pub use log::{log_up_to, parse_log, read_log, write_curve, StepLog};
use optim::{copy_all, Adam};
use validation::FloorData;
pub use validation::{
    read_validation, validation_up_to, LossProbe, Validation, ValidationLog, PROBE_ENTRIES, PROBE_SEED, PROBE_TIMES,
    TIME_QUARTERS,
};

pub use hierrel_config::train::{
    DataConfig, DiffusionLoss, TrainConfig, TrainParams, CONFIG_FILE, CURVE_FILE, HELDOUT_CURVE_FILE, LOG_FILE,
    MAX_BATCH, MAX_DIFFUSION_STEPS, OPTIMIZER_FILE, SNAPSHOT_DIR, SPIKE_WINDOW, TRAINING_WEIGHTS_FILE, VALIDATION_FILE,
    WARM_START_WARMUP,
};

/// What a run reads besides the configuration, checked without training: the data
/// set (its rooms load and some are training rooms of the room type) and the
/// `init_from` model (it loads). `config_dir` resolves relative paths. An
/// `init_from` folder that does not exist yet (a pipeline's earlier stage writes it)
/// is not an error: it comes back as a warning.
pub fn check_sources(cfg: &TrainConfig, config_dir: &Path) -> Result<Vec<String>, ModelError> {
    let mut warnings = Vec::new();
    if cfg.data.dataset.is_some() {
        training_scenes(cfg, config_dir)?;
    }
    if let Some(p) = &cfg.train.init_from {
        let p = if p.is_absolute() { p.clone() } else { config_dir.join(p) };
        if p.exists() {
            let src = LayoutModel::load(&p, tch::Device::Cpu)
                .map_err(|e| ModelError::Invalid(format!("train.init_from: {e}")))?;
            if let Some(e) = warm_start_target_error(&src.card, cfg.model.prediction, cfg.train.init_retarget) {
                return Err(ModelError::file(&p, e));
            }
        } else {
            warnings.push(format!(
                "train.init_from: {} does not exist yet; a run started now would stop there",
                p.display()
            ));
        }
    }
    Ok(warnings)
}

/// Where a run's rooms come from: the `[data]` section's data set, or the generator
/// (with the procedural mesh library's variants unless `features = "zero"`).
pub fn data_source(cfg: &TrainConfig, config_dir: &Path) -> DataSource {
    let d = &cfg.data;
    match &d.dataset {
        Some(p) => DataSource::Folder(if p.is_absolute() { p.clone() } else { config_dir.join(p) }),
        None => DataSource::generator(
            hierrel_data::synth::SynthConfig {
                room: d.room,
                count: d.synth_count.unwrap_or_else(|| hierrel_data::synth::default_count(d.room)),
                seed: d.synth_seed,
                test_fraction: d.test_fraction,
            },
            d.features == "library",
        ),
    }
}

/// The rooms to train on: the non-test rooms of the data source, in canonical slot order.
pub fn training_scenes(cfg: &TrainConfig, config_dir: &Path) -> Result<Vec<Scene>, ModelError> {
    data_source(cfg, config_dir).training_rooms(cfg.data.room).map_err(data_error)
}

/// A data source's error as the trainer reports it (I/O kept as I/O).
fn data_error(e: hierrel_data::DataError) -> ModelError {
    match e {
        hierrel_data::DataError::Scene(io) => ModelError::Io(io),
        other => ModelError::Invalid(format!("data: {other}")),
    }
}

/// A training run in progress.
pub struct Trainer {
    /// The run's configuration (`config.toml`).
    pub cfg: TrainConfig,
    /// The model being trained (its training weights, not the EMA).
    pub model: LayoutModel,
    /// The run folder.
    pub dir: PathBuf,
    /// Steps done.
    pub step: u64,
    adam: Adam,
    /// The moving average of `adam.params` (same order); empty when `ema_decay` is 0.
    ema: Vec<Tensor>,
    data: TensorDataset,
    triplets: Vec<RoomTriplets>,
    /// Per data entry, the floor mask and the floor's outline (read by the floor
    /// encoder and charged by the out-of-floor term), for floor-conditioned models only.
    floors: FloorData,
    /// The held-out and training probes when `train.validate_every` is set.
    validation: Option<Validation>,
    /// The losses of the last [`SPIKE_WINDOW`] steps, for the spike guard
    /// (`train.skip_loss_spikes`); rebuilt from the log on `--resume`, so a resumed
    /// run skips the steps an uninterrupted one would.
    recent_losses: std::collections::VecDeque<f64>,
    config_text: String,
}

fn io(path: &Path) -> impl Fn(std::io::Error) -> ModelError + '_ {
    move |e| ModelError::file(path, e.to_string())
}

/// What a run folder holds besides hidden files (locks, temporary files): a new run
/// may start in a folder with nothing else, so it never writes among someone's files.
const RUN_ENTRIES: [&str; 10] = [
    CONFIG_FILE,
    LOG_FILE,
    VALIDATION_FILE,
    CURVE_FILE,
    HELDOUT_CURVE_FILE,
    TRIPLETS_FILE,
    "checkpoint",
    "checkpoint.old",
    SNAPSHOT_DIR,
    "eval",
];

/// A new run's folder is missing, empty, or a run folder without a checkpoint.
fn check_run_folder(dir: &Path) -> Result<(), ModelError> {
    let Ok(entries) = std::fs::read_dir(dir) else { return Ok(()) };
    let mut foreign: Vec<String> = entries
        .filter_map(|e| e.ok().map(|e| e.file_name().to_string_lossy().into_owned()))
        .filter(|n| !n.starts_with('.') && !RUN_ENTRIES.contains(&n.as_str()))
        .collect();
    foreign.sort();
    if let Some(first) = foreign.first() {
        return Err(ModelError::file(
            dir,
            format!(
                "is not a run folder: it holds {} entries a run does not write ('{first}'{}); a new run needs a new or empty folder (--out)",
                foreign.len(),
                if foreign.len() > 1 { ", ..." } else { "" }
            ),
        ));
    }
    Ok(())
}

impl Trainer {
    /// Opens the run folder `dir` for the configuration in `config_path`: a new run,
    /// or, with `resume`, the continuation of the checkpoint there (the configuration
    /// must match the one it was trained with, except `train.steps`). A folder with a
    /// checkpoint is never overwritten without `resume`.
    pub fn open(config_path: &Path, dir: &Path, resume: bool, device: Device) -> Result<Self, ModelError> {
        let text = std::fs::read_to_string(config_path).map_err(io(config_path))?;
        let cfg = TrainConfig::from_toml(config_path, &text)?;
        if cfg.train.threads > 0 {
            tch::set_num_threads(cfg.train.threads as i32);
        }
        let ckpt = dir.join("checkpoint");
        let old = dir.join("checkpoint.old");
        if !ckpt.join(CARD_FILE).is_file() && old.join(CARD_FILE).is_file() {
            // Killed between the two renames of a checkpoint swap.
            std::fs::rename(&old, &ckpt).map_err(io(&old))?;
        }
        let has_ckpt = ckpt.join(CARD_FILE).is_file();
        if has_ckpt && !resume {
            return Err(ModelError::file(
                dir,
                "this run folder already holds a checkpoint: pass --resume to continue it, or choose another --out",
            ));
        }
        if !has_ckpt {
            check_run_folder(dir)?;
        }
        let config_dir = config_path.parent().unwrap_or(Path::new("."));
        // With the mirror augmentation each room is followed by its mirror image, which
        // is a training room of its own from here on (its triplets, floor and entries).
        let scenes = hierrel_data::dataset::with_mirrors(training_scenes(&cfg, config_dir)?, cfg.data.mirrors);
        let refs: Vec<&Scene> = scenes.iter().collect();
        // Extracted once per run (and per change of rooms or settings), kept beside the checkpoint.
        let (triplets, _) =
            hierrel_relations::cache::load_or_build_rooms(&dir.join(TRIPLETS_FILE), &scenes, &cfg.triplets)?;
        let (mut model, step) = if has_ckpt {
            let m = LayoutModel::load(&ckpt, device)?;
            // A checkpoint of an older version continues as that version (its card and
            // encoding stay) when this build's training gives its network the same
            // numbers (version 3 under 4: only new floor models read the walls anew).
            let now = hierrel_config::model::Encoding::of_version(crate::model::MODEL_VERSION);
            if !m.encoding().same_network(&now) {
                return Err(ModelError::file(
                    &ckpt.join(CARD_FILE),
                    format!(
                        "field 'version': this checkpoint was written by an older build (model version {}); this build's training differs (version {}: ±1 classes, symmetric bounds, canonical slot order, per-part loss), so it cannot continue it: start a new run folder",
                        m.card.version,
                        crate::model::MODEL_VERSION
                    ),
                ));
            }
            let stored: TrainConfig = toml::from_str(&m.card.training)
                .map_err(|e| ModelError::file(&ckpt.join(CARD_FILE), format!("field 'training': {e}")))?;
            // What a resume may change: when to stop, when to save and how many threads to
            // use; everything that shapes the trajectory must stay.
            let comparable = |c: &TrainConfig| TrainConfig {
                train: TrainParams {
                    steps: 0,
                    snapshots: Vec::new(),
                    checkpoint_every: 1,
                    threads: 0,
                    validate_every: 0,
                    ..c.train.clone()
                },
                ..c.clone()
            };
            if comparable(&stored) != comparable(&cfg) {
                return Err(ModelError::file(
                    config_path,
                    format!(
                        "differs from the configuration the checkpoint in {} was trained with (only train.steps, train.snapshots, train.checkpoint_every, train.threads and train.validate_every may change on --resume)",
                        ckpt.display()
                    ),
                ));
            }
            let step = m.card.step;
            (m, step)
        } else {
            // The normalisation bounds are the data's, mirror augmentation or not (the
            // unmirrored rooms are every other one): a mirrored room lies in them (x and z
            // are symmetric about 0), and its yaws, the one range a mirror can widen, are
            // encoded by their cosine and sine.
            let data = scenes.iter().step_by(if cfg.data.mirrors { 2 } else { 1 });
            let bounds = Bounds::from_scenes(data, cfg.data.rotations)
                .ok_or_else(|| ModelError::Invalid("data: the training rooms hold no objects".into()))?;
            let model_cfg = widened_to(&cfg.model, cfg.data.room, &scenes);
            let mut m = LayoutModel::new_seeded(&cfg.name, cfg.data.room, bounds, &model_cfg, device, cfg.train.seed)?;
            if let Some(p) = &cfg.train.init_from {
                let p = if p.is_absolute() { p.clone() } else { config_dir.join(p) };
                let src = LayoutModel::load(&p, device)?;
                let copied = m.copy_matching(&src, cfg.train.init_retarget).map_err(|e| ModelError::file(&p, e))?;
                if copied == 0 {
                    return Err(ModelError::file(&p, "train.init_from: no tensor matches this architecture"));
                }
                m.card.warm_starts = src.card.warm_start_history();
            }
            (m, 0)
        };
        model.card.training = text.clone();
        model.card.feature_source = scenes[0].feature_source.clone();
        model.card.guidance = cfg.guidance.clone();
        if model.floor_conditioned() {
            // Where the data stands its wall pieces, for the sampler's wall snap.
            model.card.walls = hierrel_scene::metrics::wall_gaps(&scenes);
        }
        let data = TensorDataset::from_scenes(&refs, model.layout, model.card.bounds.clone(), cfg.data.rotations)
            .map_err(|e| ModelError::Invalid(format!("data: {e}")))?;
        if model.prediction() == Prediction::Edm && model.card.model.sigma_data.is_empty() {
            // EDM's data mean and scale per channel, measured once on the training entries
            // and kept in the card; the channels it does not precondition get scale 0 (x0),
            // and a left-out feature part is no data (mean 0, the floor scale under `all`).
            let (mut mean, sd) = data.channel_moments();
            let mut sd: Vec<f64> = sd.into_iter().map(|s| s.max(crate::model::MIN_SIGMA_DATA)).collect();
            if !model.card.model.diffuse_features {
                mean[model.layout.feature_range()].fill(0.0);
                sd[model.layout.feature_range()].fill(crate::model::MIN_SIGMA_DATA);
            }
            let l = model.layout;
            let range = |p: SlotPart| match p {
                SlotPart::Translation => SlotLayout::TRANSLATION,
                SlotPart::Size => SlotLayout::SIZE,
                SlotPart::Angle => SlotLayout::ANGLE,
                SlotPart::Class => l.class_range(),
                SlotPart::Feature => l.feature_range(),
            };
            let parts = &model.card.model.edm_parts;
            for (c, (m, s)) in mean.iter_mut().zip(sd.iter_mut()).enumerate() {
                if !parts.iter().any(|&p| range(p).contains(&c)) {
                    (*m, *s) = (0.0, 0.0);
                }
            }
            model.card.model.sigma_data = sd;
            model.card.model.data_mean = mean;
            model.schedule = NoiseSchedule::of_model(&model.card.model);
        }
        // Per entry (room × rotation): the mask and the outline.
        let floors = FloorData::of(&model, &scenes, data.turns);
        let validation =
            (cfg.train.validate_every > 0).then(|| Validation::of_config(&model, &cfg, config_dir)).transpose()?;
        let mut adam = Adam::new(&model, cfg.train.lr);
        if cfg.train.base_lr_scale != 1.0 {
            adam.scale_outside(&format!("{}.", crate::model::FLOOR_ENCODER), cfg.train.base_lr_scale);
        }
        // The loaded model weights are the EMA when the run keeps one; the training
        // weights are beside them.
        let ema: Vec<Tensor> = if cfg.train.ema_decay > 0.0 {
            adam.params.iter().map(|p| p.detach().copy()).collect()
        } else {
            Vec::new()
        };
        if has_ckpt {
            adam.load(&ckpt.join(OPTIMIZER_FILE))?;
            let raw = ckpt.join(TRAINING_WEIGHTS_FILE);
            // The exact training weights, where the model file holds the EMA or a
            // compact (float16) copy; a plain checkpoint without an EMA has only them.
            if raw.is_file() {
                adam.load_params(&raw)?;
            }
        }
        std::fs::create_dir_all(dir).map_err(io(dir))?;
        atomic_write(&dir.join(CONFIG_FILE), text.as_bytes())?;
        let log = dir.join(LOG_FILE);
        let val = dir.join(VALIDATION_FILE);
        let mut recent_losses = std::collections::VecDeque::with_capacity(SPIKE_WINDOW + 1);
        if has_ckpt {
            let logged = truncate_log(&log, step)?;
            recent_losses.extend(logged[logged.len().saturating_sub(SPIKE_WINDOW)..].iter().map(|r| r.loss));
            if val.exists() {
                atomic_write(&val, validation_up_to(&val, step)?.as_bytes())?;
            }
        } else {
            for f in [&log, &val] {
                if f.exists() {
                    std::fs::remove_file(f).map_err(io(f))?;
                }
            }
        }
        Ok(Self {
            cfg,
            model,
            dir: dir.to_path_buf(),
            step,
            adam,
            ema,
            data,
            triplets,
            floors,
            validation,
            recent_losses,
            config_text: text,
        })
    }

    /// Number of training entries (rooms × rotations).
    pub fn entries(&self) -> usize {
        self.data.len()
    }

    /// One optimisation step; returns its numbers (not yet logged).
    pub fn train_step(&mut self) -> StepLog {
        let t0 = std::time::Instant::now();
        let p = &self.cfg.train;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(p.seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ self.step);
        let n = self.data.len();
        let idx: Vec<usize> = (0..p.batch).map(|_| rng.gen_range(0..n)).collect();
        let device = self.model.device();
        let steps = self.model.schedule.steps() as i64;
        let t: Vec<i64> = (0..p.batch).map(|_| rng.gen_range(0..steps)).collect();
        let t = Tensor::from_slice(&t).to_device(device);
        let b = model_batch(&self.model, &self.data, &idx, device);
        let noise = NoiseSource::new(rng.gen()).randn(&b.x.size(), device);
        let mut xt = self.model.schedule.add_noise(&b.x, &noise, &t);
        if p.position_jitter_m > 0.0 {
            // The network sees each object a little off where the noise put it, and is
            // asked for the clean layout all the same (x0-prediction only: validated).
            let shift = NoiseSource::new(rng.gen()).randn(&[p.batch as i64, b.x.size()[1], 2], device);
            xt = jitter_floor_positions(&xt, &b.mask, &shift, p.position_jitter_m, &self.model.card.bounds);
        }
        let floor = self.floors.input(&self.model, &idx);
        let pred = self.model.prediction();
        // Floor models read the floor under their own first estimate of x0 half of the
        // time (self-conditioning, as sampling reads it under the previous step's x̄0),
        // under x_t otherwise (the first sampling step).
        let first_estimate =
            (floor.is_some() && self.model.encoding().floor_under_x0 && rng.gen_bool(0.5)).then(|| {
                tch::no_grad(|| {
                    let o = self.model.forward(&xt, &t, floor.as_ref());
                    let clip = self.model.encoding().x0_clip;
                    self.model.schedule.x0_from(&xt, &o, &t, pred).clamp(-clip, clip)
                })
            });
        let out = self.model.forward_at(&xt, &t, floor.as_ref(), first_estimate.as_ref());
        let target = self.model.schedule.target(&b.x, &noise, &t, pred);
        let diffusion = diffusion_term(&self.model, &out, &target, &t, p);
        // A fresh tensor: tch's `+=` is in place, and a shallow clone would alter `diffusion`.
        let mut loss = &diffusion * 1.0;
        let lc = &self.cfg.losses;
        let mut parts = [0.0f64; 6];
        if lc.any() || lc.collision > 0.0 || lc.floor > 0.0 || lc.wall > 0.0 {
            let x0h = self.model.schedule.x0_from(&xt, &out, &t, pred);
            let alpha_bar = self.model.schedule.alpha_bar_at(&t, device);
            // The x0 balance λ(t)/SNR_t (losses.epsilon_balance*), one table gather per
            // step shared by every term configured to take it.
            let balance = (lc.epsilon_balance || lc.balances_collision() || lc.balances_floor())
                .then(|| self.model.schedule.epsilon_balance(&t, pred, p.snr_weight_clip));
            let balanced = |w: Tensor, on: bool| match (&balance, on) {
                (Some(s), true) => &w * s,
                _ => w,
            };
            if lc.any() {
                let turns = self.data.turns;
                let rooms: Vec<&RoomTriplets> = idx.iter().map(|&i| &self.triplets[i / turns]).collect();
                let quarter: Vec<u8> = idx.iter().map(|&i| (i % turns) as u8).collect();
                let tb = TripletBatch::new(&rooms, &quarter, self.model.layout.slots, device);
                let mut weights = lc.alpha_bar_weight.then(|| alpha_bar.pow_tensor_scalar(lc.alpha_bar_power));
                if let (true, Some(s)) = (lc.epsilon_balance, &balance) {
                    weights = Some(weights.map_or_else(|| s.shallow_clone(), |w| w * s));
                }
                let l = relation_losses(&tb, &b.x, &x0h, &self.model.card.bounds, lc, weights.as_ref());
                for (k, (lk, w)) in l.iter().zip(lc.weights()).enumerate() {
                    if w > 0.0 {
                        loss += lk * w;
                        parts[k] = lk.double_value(&[]);
                    }
                }
            }
            if lc.collision > 0.0 {
                let w = balanced(alpha_bar.shallow_clone(), lc.balances_collision());
                let c = box_collision_loss(&x0h, &b.mask, &w, &self.model.card.bounds);
                parts[3] = c.double_value(&[]);
                loss += c * lc.collision;
            }
            // The batch's outlines, built once for the encoder, are the walls the term charges.
            if let (true, Some(fl)) = (lc.floor > 0.0, &floor) {
                let w = balanced(alpha_bar.pow_tensor_scalar(lc.floor_alpha_bar_power), lc.balances_floor());
                let f = out_of_floor_loss(&x0h, &b.mask, &fl.outlines, &w, &self.model.card.bounds);
                parts[4] = f.double_value(&[]);
                loss += f * lc.floor;
            }
            if let (true, Some(fl)) = (lc.wall > 0.0, &floor) {
                let w = alpha_bar.pow_tensor_scalar(lc.wall_alpha_bar_power);
                let f = wall_contact_loss(&x0h, &b.x, &b.mask, &fl.outlines, &w, &self.model.card.bounds);
                parts[5] = f.double_value(&[]);
                loss += f * lc.wall;
            }
        }
        self.adam.lr = p.lr_at(self.step);
        let total = loss.double_value(&[]);
        let skipped = is_spike(&mut self.recent_losses, p.skip_loss_spikes, total);
        if !skipped {
            self.adam.zero_grad();
            loss.backward();
            self.adam.step(p.grad_clip);
        }
        self.step += 1;
        if !skipped {
            self.update_ema();
        }
        StepLog {
            step: self.step,
            loss: total,
            diffusion: diffusion.double_value(&[]),
            o2r: parts[0],
            o2o: parts[1],
            c2c: parts[2],
            collision: parts[3],
            floor: parts[4],
            wall: parts[5],
            seconds: t0.elapsed().as_secs_f64(),
            lr: self.adam.lr,
            skipped,
        }
    }

    /// Measures the sampling model on the validation probes (when the run has them)
    /// and appends the line to `validation.jsonl`; returns it.
    pub fn validate(&mut self) -> Result<Option<ValidationLog>, ModelError> {
        let Some(v) = self.validation.take() else { return Ok(None) };
        let (p, step) = (self.cfg.train.clone(), self.step);
        let rec = self.with_sampling_weights(|m| v.measure(m, &p, step));
        self.validation = Some(v);
        let path = self.dir.join(VALIDATION_FILE);
        let line = serde_json::to_string(&rec).map_err(|e| ModelError::Invalid(e.to_string()))?;
        let mut f = std::fs::OpenOptions::new().create(true).append(true).open(&path).map_err(io(&path))?;
        writeln!(f, "{line}").map_err(io(&path))?;
        Ok(Some(rec))
    }

    /// Runs `f` on the model with the sampling weights in place (the EMA when the run
    /// keeps one), the training weights back afterwards.
    fn with_sampling_weights<R>(&mut self, f: impl FnOnce(&mut LayoutModel) -> R) -> R {
        if self.ema.is_empty() {
            return f(&mut self.model);
        }
        let raw: Vec<Tensor> = self.adam.params.iter().map(|p| p.detach().copy()).collect();
        copy_all(&mut self.adam.params, &self.ema);
        let r = f(&mut self.model);
        copy_all(&mut self.adam.params, &raw);
        r
    }

    /// One step of the weights' moving average (after `self.step` steps).
    fn update_ema(&mut self) {
        if self.ema.is_empty() {
            return;
        }
        let n = self.step as f64;
        let d = self.cfg.train.ema_decay.min((1.0 + n) / (10.0 + n));
        // e ← d·e + (1 − d)·p, in place.
        tch::no_grad(|| {
            for (e, p) in self.ema.iter_mut().zip(&self.adam.params) {
                let _ = e.lerp_(p, 1.0 - d);
            }
        });
    }

    /// Trains to `train.steps`, logging every step, checkpointing every
    /// `checkpoint_every` steps and at the end, and redrawing the loss curve at each
    /// checkpoint. `progress` sees every step's numbers.
    pub fn run(&mut self, mut progress: impl FnMut(&StepLog)) -> Result<(), ModelError> {
        let log_path = self.dir.join(LOG_FILE);
        let mut log = std::fs::OpenOptions::new().create(true).append(true).open(&log_path).map_err(io(&log_path))?;
        if self.step == 0 {
            self.validate()?;
        }
        while self.step < self.cfg.train.steps {
            let rec = self.train_step();
            if !rec.loss.is_finite() {
                return Err(ModelError::Invalid(format!(
                    "step {}: the loss is not finite ({}); the last checkpoint is kept — lower train.lr",
                    rec.step, rec.loss
                )));
            }
            let line = serde_json::to_string(&rec).map_err(|e| ModelError::Invalid(e.to_string()))?;
            writeln!(log, "{line}").map_err(io(&log_path))?;
            progress(&rec);
            let every = self.cfg.train.validate_every;
            if every > 0 && (self.step.is_multiple_of(every) || self.step == self.cfg.train.steps) {
                self.validate()?;
            }
            if self.step.is_multiple_of(self.cfg.train.checkpoint_every) || self.step == self.cfg.train.steps {
                log.flush().map_err(io(&log_path))?;
                self.checkpoint()?;
                let name = self.dir.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
                write_curve(&self.dir, &name)?;
            }
            if self.cfg.train.snapshots.contains(&self.step) {
                self.snapshot()?;
            }
        }
        Ok(())
    }
}

/// The spike guard: whether a step of this loss is to be skipped — its loss above
/// `factor` (`train.skip_loss_spikes`; 0: off) times the median of a full window of the
/// steps before, or not a number. The loss joins the window either way.
fn is_spike(recent: &mut std::collections::VecDeque<f64>, factor: f64, loss: f64) -> bool {
    let spike = factor > 0.0
        && recent.len() == SPIKE_WINDOW
        && (loss.is_nan() || loss > factor * median(recent.iter().copied()));
    recent.push_back(loss);
    if recent.len() > SPIKE_WINDOW {
        recent.pop_front();
    }
    spike
}

/// The median of `values` (the mean of the middle two for an even count; 0 for none).
fn median(values: impl Iterator<Item = f64>) -> f64 {
    let mut v: Vec<f64> = values.collect();
    v.sort_by(f64::total_cmp);
    match v.len() {
        0 => 0.0,
        n if n % 2 == 1 => v[n / 2],
        n => 0.5 * (v[n / 2 - 1] + v[n / 2]),
    }
}

/// The entries `idx` of `data` as a batch for `model`: a shape feature the model
/// does not diffuse is no data (zeros, noised like the rest, outside the loss).
fn model_batch(model: &LayoutModel, data: &TensorDataset, idx: &[usize], device: Device) -> RoomBatch {
    let b = data.batch(idx, device);
    if !model.card.model.diffuse_features {
        let fr = model.layout.feature_range();
        let _ = b.x.narrow(-1, fr.start as i64, fr.len() as i64).zero_();
    }
    b
}

/// The diffusion term of a batch: the squared error of the network's output `out`
/// against its `target`, weighted by the clipped SNR when `train.snr_weight_clip`
/// says, averaged flat or per part (box, class, and feature when diffused).
fn diffusion_term(model: &LayoutModel, out: &Tensor, target: &Tensor, t: &Tensor, p: &TrainParams) -> Tensor {
    let sq = match p.snr_weight_clip {
        Some(clip) => (out - target).square() * model.schedule.snr_clip_weights(t, model.prediction(), clip),
        None => (out - target).square(),
    };
    let part = |r: std::ops::Range<usize>| sq.narrow(-1, r.start as i64, r.len() as i64).mean(Kind::Float);
    let fr = model.layout.feature_range();
    match (p.diffusion_loss, model.card.model.diffuse_features) {
        (DiffusionLoss::Flat, true) => sq.mean(Kind::Float),
        (DiffusionLoss::Flat, false) => part(0..fr.start),
        (DiffusionLoss::PerPart, true) => part(0..8) + part(model.layout.class_range()) + part(fr),
        (DiffusionLoss::PerPart, false) => part(0..8) + part(model.layout.class_range()),
    }
}

/// `cfg` with as many object slots as the largest of `scenes` holds, when that is more
/// than the room type's default and `model.slots` is not set (3D-FRONT bedrooms as ATISS
/// keeps them hold up to 13 objects; the default bedroom layout has 12).
fn widened_to(cfg: &ModelConfig, room: RoomType, scenes: &[Scene]) -> ModelConfig {
    let largest = scenes.iter().map(|s| s.objects.len()).max().unwrap_or(0);
    if cfg.slots.is_none() && largest > room.max_objects() {
        eprintln!(
            "note: the largest training room holds {largest} objects, more than the {} slots of a {room} layout: this model gets {largest} slots",
            room.max_objects()
        );
        return ModelConfig { slots: Some(largest), ..cfg.clone() };
    }
    cfg.clone()
}
