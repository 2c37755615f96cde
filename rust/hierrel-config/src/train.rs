//! A training configuration (`hierrel train --config FILE`, TOML) and the files of a
//! run folder, parsed and checked without libtorch; `hierrel_model::train` runs it.

use crate::guidance::GuidanceConfig;
use crate::losses::RelationLossConfig;
use crate::model::{ModelConfig, Prediction};
use crate::ConfigError;
use hierrel_relations::TripletConfig;
use hierrel_scene::RoomType;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// File name of the copy of the training configuration in a run folder.
pub const CONFIG_FILE: &str = "config.toml";
/// Largest `train.batch` (rooms per step): beyond it one step's tensors outgrow any
/// machine this runs on.
pub const MAX_BATCH: usize = 65_536;
/// Largest `losses.res` (the soft-IoU render side, pixels).
pub const MAX_LOSS_RES: i64 = 1024;
/// Largest `model.diffusion_steps`.
pub const MAX_DIFFUSION_STEPS: usize = 100_000;
/// File name of a run folder's training log, one JSON object per line.
pub const LOG_FILE: &str = "log.jsonl";
/// File name of a run folder's loss-curve plot (PNG).
pub const CURVE_FILE: &str = "loss.png";
/// A run's held-out and training-room losses at fixed noise (`train.validate_every`).
pub const VALIDATION_FILE: &str = "validation.jsonl";
/// The held-out and training probes of `validation.jsonl` against the step, on a linear scale.
pub const HELDOUT_CURVE_FILE: &str = "heldout.png";
/// File name of a checkpoint's Adam state (safetensors), for resuming.
pub const OPTIMIZER_FILE: &str = "optimizer.safetensors";
/// The raw (non-averaged) training weights of a checkpoint whose model weights are the EMA.
pub const TRAINING_WEIGHTS_FILE: &str = "training_weights.safetensors";
/// The run folder's copies of the sampling model at `train.snapshots` steps.
pub const SNAPSHOT_DIR: &str = "snapshots";

/// Where the training rooms come from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DataConfig {
    /// The room type trained on: the generator's, and the only type kept from
    /// `dataset`.
    pub room: RoomType,
    /// A scene file or folder (relative paths are relative to the config file).
    /// Without it, rooms come from the built-in generator.
    #[serde(default)]
    pub dataset: Option<PathBuf>,
    /// Generator: number of rooms (default: the paper's count for the room type).
    #[serde(default)]
    pub synth_count: Option<usize>,
    /// Generator: seed of the whole set (default 0).
    #[serde(default)]
    pub synth_seed: u64,
    /// Generator: object features from the mesh library (`library`) or zeros (`zero`).
    #[serde(default = "library")]
    pub features: String,
    /// Share of generated rooms held out as test (never trained on).
    #[serde(default = "test_fraction")]
    pub test_fraction: f64,
    /// DiffuScene's augmentation: every room also in its three quarter turns.
    #[serde(default = "yes")]
    pub rotations: bool,
    /// The mirror augmentation: every training room also mirrored in x = 0
    /// (`hierrel_data::dataset::mirror_x`), its triplets extracted from the mirrored
    /// room; with `rotations`, eight entries per room. Off by default (the paper's).
    #[serde(default)]
    pub mirrors: bool,
}

fn library() -> String {
    "library".into()
}
fn test_fraction() -> f64 {
    0.2
}
fn yes() -> bool {
    true
}

/// Optimisation settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrainParams {
    /// Optimisation steps of the run (default 10 000).
    pub steps: u64,
    /// Rooms per step, drawn at random from the training entries (default 128; 1 to
    /// [`MAX_BATCH`]).
    pub batch: usize,
    /// Adam's learning rate before the warm-up and decay (default 2e-4; above 0).
    pub lr: f64,
    /// Gradients are scaled down to this global norm when above it (0: no clipping).
    pub grad_clip: f64,
    /// Seed of the network's initialisation and of every step's rooms, time steps
    /// and noise (default 0).
    pub seed: u64,
    /// A checkpoint is written every this many steps, and at the end (default 500;
    /// at least 1).
    pub checkpoint_every: u64,
    /// Cosine decay of the learning rate from `lr` to `lr · lr_final_ratio` over
    /// `steps` (1 = constant, DiffuScene's choice).
    pub lr_final_ratio: f64,
    /// CPU threads for libtorch; 0 = all.
    pub threads: usize,
    /// Start from this model's weights (a model or run folder; relative to the config
    /// file): every tensor of the same name and shape is copied, the rest (e.g. a new
    /// floor encoder) keeps its initialisation. The normalisation bounds must match.
    pub init_from: Option<PathBuf>,
    /// Let `init_from` start from a model that predicts another target than this
    /// run's `model.prediction` (a deliberate change of target: the output head, trained
    /// for the source's target, relearns during the warm-up). Off, the default: such
    /// a warm start is refused, since the copied head would answer the wrong question.
    pub init_retarget: bool,
    /// Decay of the exponential moving average of the weights that the checkpoints
    /// hold for sampling (the shipped configurations use 0.999). 0, the default so
    /// that configurations written before it keep their meaning = off: the
    /// checkpoints hold the training weights. The
    /// effective decay warms up as `min(ema_decay, (1 + n) / (10 + n))` after n steps.
    pub ema_decay: f64,
    /// Linear warm-up of the learning rate over the first steps: step n (from 1) runs
    /// at `lr · min(1, n / warmup_steps)` times the schedule. Default: 0 from scratch,
    /// [`WARM_START_WARMUP`] with `init_from` — a warm start begins with fresh Adam
    /// moments, whose first steps at the full rate undo what the source model learnt
    /// (bedroom-uncond's loss went 0.025 → 0.32 on its first update without it).
    pub warmup_steps: Option<u64>,
    /// How the diffusion loss averages a slot (default: per part, DiffuScene's).
    pub diffusion_loss: DiffusionLoss,
    /// `[lo, hi]`: the diffusion loss of every step, written as an error on x̄0,
    /// weighted by `SNR_t = ᾱ_t/(1 − ᾱ_t)` clipped to `[lo, hi]`, whatever
    /// `model.prediction` is (the weights average 1 over the schedule). `[0, 5]` is
    /// Min-SNR-5 (Hang et al. 2023); `[1, 1]` is x0-prediction's own loss (every step
    /// alike) and `[0, inf]` ε's (SNR-weighted: the nearly clean steps dominate).
    /// Absent (the default): the target's own unweighted loss.
    pub snr_weight_clip: Option<[f64; 2]>,
    /// Standard deviation (metres) of a Gaussian jitter added to each real object's
    /// floor-plane position (x and z) in the network's input `x_t`, the target left
    /// the clean layout: the steps near the clean end, which in training only ever see
    /// noised data, learn to move a misplaced piece back to where the data has it (at
    /// sampling they see the network's own layouts, off by centimetres: exposure
    /// bias). Needs `model.prediction = "x0"` (under ε or v the target would absorb
    /// the jitter divided by `√(1 − ᾱ_t)`). 0, the default: off.
    pub position_jitter_m: f64,
    /// Steps at which a copy of the sampling model (float16) is kept in
    /// `snapshots/step-NNNNNNN/`, for quality-against-compute curves of one run.
    pub snapshots: Vec<u64>,
    /// Checkpoints small enough to commit: the sampling weights in float16 and Adam's
    /// moments in bfloat16 (the training weights stay float32, so a resumed run
    /// continues from the exact weights). Off: everything float32.
    pub compact_checkpoints: bool,
    /// Every this many steps (and before the first), the diffusion loss of the
    /// sampling model at fixed noise on the data source's held-out (test) rooms and on
    /// as many training rooms, into `validation.jsonl` and the loss curve: the gap
    /// between the two says when a run starts learning its training rooms rather than
    /// the distribution. 0, the default: off. May change on `--resume`.
    pub validate_every: u64,
    /// Learning-rate factor of every tensor outside the floor encoder (`floor.*`) of a
    /// floor-conditioned model: 0 freezes the denoiser it warm-starts from and trains
    /// the encoder alone (ControlNet's recipe against a small paired set: the frozen
    /// network cannot learn its training floors' rooms), between 0 and 1 trains it
    /// slower. 1, the default: every tensor at `lr`.
    pub base_lr_scale: f64,
    /// A step whose loss exceeds this many times the median loss of the
    /// [`SPIKE_WINDOW`] steps before it is not applied: no change to the weights, Adam's
    /// moments or the EMA; the step is logged with `"skipped": true` and its loss
    /// joins the window, so a lasting rise of the loss (a new stage, a change of rate)
    /// is let through once it is the median. The guard waits for a full window. It is
    /// for the single outlier batches (one room's noise draw with a squared error of
    /// 20, 7–36 times the median) that have set runs back; a run that is diverging
    /// shows a ramp over a few steps, which it does not catch. 0, the default: off;
    /// else above 1 (5 is above every ordinary step of the committed runs' logs).
    pub skip_loss_spikes: f64,
}

/// How the diffusion loss averages a slot's numbers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum DiffusionLoss {
    /// The mean over each part (box 8, class C+1, feature 32), summed: DiffuScene's
    /// `loss_separate`, which gives the box a third of the loss.
    #[default]
    PerPart,
    /// One mean over every number of the slot (the box gets 8 of 62 shares).
    Flat,
}

/// Steps whose median loss the spike guard (`train.skip_loss_spikes`) compares a step's loss with.
pub const SPIKE_WINDOW: usize = 200;

/// Warm-up steps of a warm start (`train.init_from`) unless `train.warmup_steps` says.
pub const WARM_START_WARMUP: u64 = 500;

impl TrainParams {
    /// The warm-up in force.
    pub fn warmup(&self) -> u64 {
        self.warmup_steps.unwrap_or(if self.init_from.is_some() { WARM_START_WARMUP } else { 0 })
    }

    /// The learning rate of step `n` (0-based: the rate the `n+1`-th update uses).
    pub fn lr_at(&self, n: u64) -> f64 {
        let progress = n as f64 / self.steps.max(1) as f64;
        let r = self.lr_final_ratio.clamp(0.0, 1.0);
        let cosine = r + (1.0 - r) * 0.5 * (1.0 + (std::f64::consts::PI * progress.min(1.0)).cos());
        let w = self.warmup();
        let ramp = if w == 0 { 1.0 } else { ((n + 1) as f64 / w as f64).min(1.0) };
        self.lr * cosine * ramp
    }
}

impl Default for TrainParams {
    fn default() -> Self {
        Self {
            steps: 10_000,
            batch: 128,
            lr: 2e-4,
            grad_clip: 10.0,
            seed: 0,
            checkpoint_every: 500,
            lr_final_ratio: 1.0,
            threads: 0,
            init_from: None,
            init_retarget: false,
            ema_decay: 0.0,
            warmup_steps: None,
            diffusion_loss: DiffusionLoss::PerPart,
            snr_weight_clip: None,
            position_jitter_m: 0.0,
            snapshots: Vec::new(),
            compact_checkpoints: false,
            validate_every: 0,
            base_lr_scale: 1.0,
            skip_loss_spikes: 0.0,
        }
    }
}

/// A whole training configuration (`hierrel train --config FILE`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainConfig {
    /// The model's name (`bedroom-uncond`, ...).
    pub name: String,
    /// `[data]`: where the training rooms come from.
    pub data: DataConfig,
    /// `[model]`: the architecture and diffusion settings (absent: the defaults).
    #[serde(default)]
    pub model: ModelConfig,
    /// `[train]`: optimisation settings (absent: the defaults).
    #[serde(default)]
    pub train: TrainParams,
    /// Triplet-loss weights and form; `[losses]` absent = the paper's three losses.
    #[serde(default)]
    pub losses: RelationLossConfig,
    /// `[triplets]`: triplet extraction parameters (absent: the paper's).
    #[serde(default)]
    pub triplets: TripletConfig,
    /// Sampling-time guidance and settle settings written into the model card
    /// (absent: the defaults of [`GuidanceConfig`]).
    #[serde(default)]
    pub guidance: Option<GuidanceConfig>,
}

impl TrainConfig {
    /// Parses TOML text; errors name the file, the field and what was expected.
    pub fn from_toml(path: &Path, text: &str) -> Result<Self, ConfigError> {
        let cfg: TrainConfig =
            toml::from_str(text).map_err(|e| ConfigError::file(path, e.to_string().trim().to_string()))?;
        cfg.check().map_err(|m| ConfigError::file(path, m))?;
        Ok(cfg)
    }

    /// Reads and checks the configuration file `path` ([`TrainConfig::from_toml`]).
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let text = crate::read_text(path)?;
        Self::from_toml(path, &text)
    }

    fn check(&self) -> Result<(), String> {
        let t = &self.train;
        if !(1..=MAX_BATCH).contains(&t.batch) {
            return Err(format!("field 'train.batch': expected 1 to {MAX_BATCH}, found {}", t.batch));
        }
        if !(2..=MAX_DIFFUSION_STEPS).contains(&self.model.diffusion_steps) {
            return Err(format!(
                "field 'model.diffusion_steps': expected 2 to {MAX_DIFFUSION_STEPS}, found {}",
                self.model.diffusion_steps
            ));
        }
        if t.threads > 1024 {
            return Err(format!("field 'train.threads': expected 0 (all) to 1024, found {}", t.threads));
        }
        if let Some(n) = self.data.synth_count {
            if !(1..=hierrel_data::synth::MAX_COUNT).contains(&n) {
                return Err(format!(
                    "field 'data.synth_count': expected 1 to {}, found {n}",
                    hierrel_data::synth::MAX_COUNT
                ));
            }
        }
        self.triplets.validate().map_err(|e| format!("field 'triplets.{}", e.replacen(':', "':", 1)))?;
        // The network's sizes (a zero or huge size would fail inside libtorch).
        self.model.denoiser_config().map_err(|e| e.to_string())?;
        self.model.check_slots().map_err(|e| e.to_string())?;
        if !(t.lr.is_finite() && t.lr > 0.0) {
            return Err(format!("field 'train.lr': expected a positive number, found {}", t.lr));
        }
        if !(0.0..=1.0).contains(&t.lr_final_ratio) {
            return Err(format!("field 'train.lr_final_ratio': expected 0 ≤ r ≤ 1, found {}", t.lr_final_ratio));
        }
        if !(0.0..1.0).contains(&t.ema_decay) {
            return Err(format!("field 'train.ema_decay': expected 0 ≤ d < 1, found {}", t.ema_decay));
        }
        if let Some(g) = &self.guidance {
            g.validate(self.model.diffusion_steps, self.model.floor_conditioned)?;
        }
        if t.checkpoint_every == 0 {
            return Err("field 'train.checkpoint_every': expected at least 1".into());
        }
        if !(0.0..1.0).contains(&self.data.test_fraction) {
            return Err(format!("field 'data.test_fraction': expected 0 ≤ f < 1, found {}", self.data.test_fraction));
        }
        if !["library", "zero"].contains(&self.data.features.as_str()) {
            return Err(format!("field 'data.features': expected 'library' or 'zero', found '{}'", self.data.features));
        }
        if self.name.trim().is_empty() || self.name.contains(['/', '\\']) {
            return Err(format!("field 'name': expected a plain model name, found '{}'", self.name));
        }
        let l = &self.losses;
        if l.weights().iter().chain([&l.collision, &l.floor, &l.wall]).any(|w| !w.is_finite() || *w < 0.0) {
            return Err("field 'losses': expected non-negative finite weights".into());
        }
        if !(4..=MAX_LOSS_RES).contains(&l.res) {
            return Err(format!("field 'losses.res': expected 4 to {MAX_LOSS_RES} pixels, found {}", l.res));
        }
        if !(l.sigma_ndc.is_finite() && l.sigma_ndc > 0.0 && l.sigma_ndc <= 1.0) {
            return Err(format!("field 'losses.sigma_ndc': expected a blur in (0, 1], found {}", l.sigma_ndc));
        }
        if let Some([lo, hi]) = t.snr_weight_clip {
            if !(lo.is_finite() && lo >= 0.0 && hi >= lo && hi > 0.0) {
                return Err(format!(
                    "field 'train.snr_weight_clip': expected [lo, hi] with 0 ≤ lo ≤ hi, hi > 0 (Min-SNR-5: [0, 5]), found [{lo}, {hi}]"
                ));
            }
        }
        if !(t.position_jitter_m.is_finite() && (0.0..=1.0).contains(&t.position_jitter_m)) {
            return Err(format!(
                "field 'train.position_jitter_m': expected a standard deviation in metres from 0 (off) to 1, found {}",
                t.position_jitter_m
            ));
        }
        if t.position_jitter_m > 0.0 && self.model.prediction != Prediction::X0 {
            return Err(format!(
                "field 'train.position_jitter_m': needs model.prediction = \"x0\" (the target stays the clean layout), found \"{}\"",
                self.model.prediction
            ));
        }
        for (field, given) in [("sigma_data", &self.model.sigma_data), ("data_mean", &self.model.data_mean)] {
            if !given.is_empty() && self.model.prediction != Prediction::Edm {
                return Err(format!(
                    "field 'model.{field}': only an edm model has per-channel data statistics, found model.prediction = \"{}\"",
                    self.model.prediction
                ));
            }
        }
        if self.model.edm_parts != crate::model::default_edm_parts() && self.model.prediction != Prediction::Edm {
            return Err(format!(
                "field 'model.edm_parts': has no effect unless model.prediction = \"edm\", found \"{}\"",
                self.model.prediction
            ));
        }
        if self.model.prediction == Prediction::Edm && self.model.edm_parts.is_empty() {
            return Err("field 'model.edm_parts': expected at least one of \"translation\", \"size\", \"angle\", \"class\", \"feature\" (with none, the model is x0's: model.prediction = \"x0\")".into());
        }
        if self.model.prediction == Prediction::Edm
            && t.snr_weight_clip.is_none()
            && (l.epsilon_balance || l.balances_collision() || l.balances_floor())
        {
            return Err("field 'losses.epsilon_balance': with model.prediction = \"edm\" the diffusion loss weights each channel by its own data scale; give train.snr_weight_clip (its weights are x0's) to balance a term against it".into());
        }
        if !(t.grad_clip.is_finite() && t.grad_clip >= 0.0) {
            return Err(format!(
                "field 'train.grad_clip': expected a norm ≥ 0 (0: no clipping), found {}",
                t.grad_clip
            ));
        }
        for (field, power) in [
            ("alpha_bar_power", l.alpha_bar_power),
            ("floor_alpha_bar_power", l.floor_alpha_bar_power),
            ("wall_alpha_bar_power", l.wall_alpha_bar_power),
        ] {
            if !(power >= 1.0 && power.is_finite()) {
                return Err(format!("field 'losses.{field}': expected a finite power ≥ 1, found {power}"));
            }
        }
        if l.alpha_bar_power != 1.0 && !l.alpha_bar_weight {
            return Err(format!(
                "field 'losses.alpha_bar_power': {} has no effect without losses.alpha_bar_weight = true",
                l.alpha_bar_power
            ));
        }
        if l.epsilon_balance_box_terms && l.collision == 0.0 && l.floor == 0.0 {
            return Err("field 'losses.epsilon_balance_box_terms': has no effect with losses.collision and \
                 losses.floor both 0 (it balances those two terms)"
                .to_string());
        }
        if l.epsilon_balance_floor && l.floor == 0.0 {
            return Err("field 'losses.epsilon_balance_floor': has no effect with losses.floor = 0 (it balances \
                 the out-of-floor term)"
                .to_string());
        }
        if l.epsilon_balance_floor && l.epsilon_balance_box_terms {
            return Err("field 'losses.epsilon_balance_floor': losses.epsilon_balance_box_terms already balances \
                 the out-of-floor term (set one of the two)"
                .to_string());
        }
        if l.wall > 0.0 && !self.model.floor_conditioned {
            return Err(format!(
                "field 'losses.wall': the wall-contact term needs model.floor_conditioned = true (found weight {})",
                l.wall
            ));
        }
        if !(t.skip_loss_spikes == 0.0 || (t.skip_loss_spikes.is_finite() && t.skip_loss_spikes > 1.0)) {
            return Err(format!(
                "field 'train.skip_loss_spikes': expected 0 (off) or a factor on the median loss above 1, found {}",
                t.skip_loss_spikes
            ));
        }
        if !(0.0..=1.0).contains(&t.base_lr_scale) {
            return Err(format!("field 'train.base_lr_scale': expected 0 ≤ s ≤ 1, found {}", t.base_lr_scale));
        }
        if t.base_lr_scale != 1.0 && !self.model.floor_conditioned {
            return Err(format!(
                "field 'train.base_lr_scale': scales the tensors outside a floor encoder, so it needs model.floor_conditioned = true (found {})",
                t.base_lr_scale
            ));
        }
        if l.floor > 0.0 && !self.model.floor_conditioned {
            return Err(format!(
                "field 'losses.floor': the out-of-floor term needs model.floor_conditioned = true (found weight {})",
                l.floor
            ));
        }
        Ok(())
    }
}
