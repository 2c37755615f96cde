//! `model.json`, the card of a model folder (beside `model.safetensors`): room type,
//! class list, slot layout, normalisation bounds, the architecture and diffusion
//! settings, and what its version says about the numbers the model works on. Read and
//! checked here without libtorch; `hierrel_model::model::LayoutModel` builds the
//! network from it.

use crate::denoiser::{DenoiserConfig, DenoiserKind};
use crate::ConfigError;
use hierrel_data::dataset::{Bounds, ClassCode, SlotLayout};
use hierrel_scene::RoomType;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// What the network predicts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Prediction {
    /// The added noise ε (DDPM; the paper).
    #[default]
    Epsilon,
    /// `v = √ᾱ·ε − √(1−ᾱ)·x0` (Salimans & Ho).
    V,
    /// The clean layout `x0` itself (DiffuScene's `model_mean_type = 'x0'`).
    X0,
    /// EDM's preconditioning (Karras et al., NeurIPS 2022) per channel, on this
    /// schedule, about each channel's data mean `μ` ([`ModelConfig::data_mean`]):
    /// `x̄0 = μ + c_skip·(x_t − √ᾱ·μ) + c_out·F` with `c_skip = σ_d²·√ᾱ / D`,
    /// `c_out = σ_d·√(1−ᾱ) / √D`, `D = 1 − ᾱ + ᾱ·σ_d²`, for each channel's data scale
    /// `σ_d` ([`ModelConfig::sigma_data`]; both measured on the training rooms): the
    /// input passes through at the clean end as under ε, the output is the layout's own
    /// at the noisy end as under x0. At `μ = 0`, `σ_d = 1` it is v's parameterisation.
    /// A channel of scale 0 is predicted as under x0 ([`ModelConfig::edm_parts`]).
    Edm,
}

/// A part of the slot vector (`hierrel_data::dataset::SlotLayout`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SlotPart {
    /// The position (x, y, z).
    Translation,
    /// The half-extents.
    Size,
    /// cos θ, sin θ of the yaw.
    Angle,
    /// The ±1 class one-hot with "empty".
    Class,
    /// The 32-d shape feature.
    Feature,
}

/// The parts an `edm` model preconditions by default: position and size. Preconditioned
/// on the bedrooms at 5 k steps, the yaw came out between its four data values (the
/// input's noisy angle passed through: pieces turned off the walls' axes) and the ±1
/// class channels were decided late (a rare class's channel asks the network for
/// outputs near 10 where it is present); docs/results.md, "EDM's preconditioning".
pub fn default_edm_parts() -> Vec<SlotPart> {
    vec![SlotPart::Translation, SlotPart::Size]
}

impl std::fmt::Display for Prediction {
    /// The configuration's spelling (`model.prediction`).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Prediction::Epsilon => "epsilon",
            Prediction::V => "v",
            Prediction::X0 => "x0",
            Prediction::Edm => "edm",
        })
    }
}

/// Value of a model card's `format` field; [`ModelCard::from_json`] refuses any other.
pub const MODEL_FORMAT: &str = "hierrel.model";
/// 2: floor-conditioned models have the per-slot floor context (version-1 floor
/// models, with the global floor vector only, must be retrained; unconditional
/// version-1 models load as they are).
/// 3: classes are coded ±1, `x̄0` is clamped to ±1 when sampling, the `small` preset
/// has full attention at every level, and floor models read the floor under the
/// `x̄0` estimate (see [`Encoding`]). Version-2 models load and sample as they were
/// trained.
/// 4: floor models read the walls exactly, from the floor's outline: its bounding box
/// (version 3: from the 64² mask, to a cell: ±9.7 cm in living rooms) and, per slot,
/// the distance to the first wall along ±x and ±z and whether the slot's centre is on
/// the floor. Unconditional models are the same as version 3's (they load, resume
/// and warm-start across the two); version-3 floor models keep the mask's walls.
pub const MODEL_VERSION: u32 = 4;

/// What a card's version says about the numbers a model works on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Encoding {
    /// How the class one-hot is coded: ±1 from version 3, 0/1 before.
    pub classes: ClassCode,
    /// `x̄0` is clamped to `±x0_clip` at every sampling step.
    pub x0_clip: f64,
    /// The floor encoder samples its per-slot features under the `x̄0` estimate
    /// (self-conditioning) instead of the noisy `x_t`.
    pub floor_under_x0: bool,
    /// `small` means the version-2 network (linear attention on its levels).
    pub legacy_small: bool,
    /// The floor encoder reads the walls from the floor's outline (version 4): the
    /// exact bounding box, and per slot the distances to the first wall along ±x and
    /// ±z and an on-floor flag; before, the bounding box of the mask's cells only.
    pub floor_walls_exact: bool,
}

impl Encoding {
    /// The encoding of a card of `version`: from 3 on, ±1 classes, `x̄0` clamped to
    /// ±1 and the floor read under `x̄0`; before, 0/1 classes, a ±3 clamp, the floor
    /// read under `x_t` and the version-2 `small` network.
    pub fn of_version(version: u32) -> Self {
        let floor_walls_exact = version >= 4;
        if version >= 3 {
            Self {
                classes: ClassCode::Signed,
                x0_clip: 1.0,
                floor_under_x0: true,
                legacy_small: false,
                floor_walls_exact,
            }
        } else {
            Self {
                classes: ClassCode::Binary,
                x0_clip: 3.0,
                floor_under_x0: false,
                legacy_small: true,
                floor_walls_exact,
            }
        }
    }

    /// True when the two encodings give an unconditional network the same numbers
    /// (classes, clamp, attention): its weights carry over between them, and a run of
    /// one may continue under the other. The floor reading is apart
    /// ([`Encoding::same_floor_reading`]).
    pub fn same_network(&self, other: &Encoding) -> bool {
        (self.classes, self.x0_clip, self.legacy_small) == (other.classes, other.x0_clip, other.legacy_small)
    }

    /// True when a floor encoder reads the floor the same way under both encodings.
    pub fn same_floor_reading(&self, other: &Encoding) -> bool {
        (self.floor_under_x0, self.floor_walls_exact) == (other.floor_under_x0, other.floor_walls_exact)
    }
}
/// File name of a model folder's weights (safetensors, beside [`CARD_FILE`]).
pub const WEIGHTS_FILE: &str = "model.safetensors";
/// File name of a model folder's card ([`ModelCard`], JSON).
pub const CARD_FILE: &str = "model.json";

/// The architecture and diffusion settings of a model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelConfig {
    /// Denoiser preset (`small`, `wide`, `transformer`, `relational` or `paper`); `denoiser`
    /// overrides it when given.
    #[serde(default = "default_preset")]
    pub preset: String,
    /// Explicit network sizes; `None` (the default) takes the preset's.
    #[serde(default)]
    pub denoiser: Option<DenoiserConfig>,
    /// What the network predicts (absent: ε, the paper's).
    #[serde(default)]
    pub prediction: Prediction,
    /// Condition on the 64×64 floor mask.
    #[serde(default)]
    pub floor_conditioned: bool,
    /// Diffusion steps of the linear schedule (1e-4 → 0.02).
    #[serde(default = "default_steps")]
    pub diffusion_steps: usize,
    /// Diffuse the 32-d shape feature with the layout (DiffuScene). `false`: the
    /// feature part is left out of the diffusion (held at zero, outside the loss) and
    /// each generated object's feature is retrieved afterwards by class (ATISS's way;
    /// see `hierrel_model::generate`).
    #[serde(default = "default_true")]
    pub diffuse_features: bool,
    /// Object slots (the most objects a room may hold). Absent: the room type's
    /// ([`RoomType::max_objects`]: 12 for bedrooms, 21 otherwise); training on rooms
    /// that hold more (ATISS keeps 3D-FRONT bedrooms of up to 13) widens the new
    /// model to its largest room and records the count here.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub slots: Option<usize>,
    /// Floor models (version 4 on): the floor encoder also reads, per slot, the vector
    /// from the back edge of its box (in the layout estimate) to the nearest point of
    /// the outline and that point's signed distance — where its wall is from the
    /// piece's back, where the version-4 inputs give it from the centre along the axes.
    /// Off by default (on the dining recipe at 2 k steps it did not bring the wall
    /// pieces closer to their walls, docs/results.md).
    #[serde(default, skip_serializing_if = "is_false")]
    pub floor_back_edges: bool,
    /// `model.prediction = "edm"`: the data's scale `σ_d` per slot channel (the
    /// standard deviation of each channel about [`ModelConfig::data_mean`] over the
    /// training entries, at least [`MIN_SIGMA_DATA`]; 0 for a channel predicted as x0).
    /// Written by training into the model's card; a configuration leaves it out (given,
    /// it must have one value per channel).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub sigma_data: Vec<f64>,
    /// `model.prediction = "edm"`: the data's mean `μ` per slot channel, the centre of
    /// the preconditioning (a ±1 class channel is mostly −1). Written by training
    /// beside `sigma_data`; empty reads as 0 (the first edm runs: `σ_d` was then the
    /// root mean square).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub data_mean: Vec<f64>,
    /// `model.prediction = "edm"`: the parts whose channels training measures a scale
    /// for and so preconditions ([`default_edm_parts`]: `["translation", "size"]`); the
    /// others get scale 0 and are predicted as x0.
    #[serde(default = "default_edm_parts", skip_serializing_if = "is_default_edm_parts")]
    pub edm_parts: Vec<SlotPart>,
}

fn is_default_edm_parts(v: &Vec<SlotPart>) -> bool {
    *v == default_edm_parts()
}

/// The smallest per-channel data scale `σ_d` of an `edm` model: a channel the data
/// holds at zero (the shape feature left out of the diffusion) keeps finite
/// preconditioning.
pub const MIN_SIGMA_DATA: f64 = 0.05;

fn is_false(v: &bool) -> bool {
    !*v
}

/// Most object slots a model may have.
pub const MAX_SLOTS: usize = 64;

fn default_true() -> bool {
    true
}

fn default_preset() -> String {
    "small".into()
}

fn default_steps() -> usize {
    1000
}

impl Default for ModelConfig {
    fn default() -> Self {
        Self {
            preset: default_preset(),
            denoiser: None,
            prediction: Prediction::Epsilon,
            floor_conditioned: false,
            diffusion_steps: 1000,
            diffuse_features: true,
            slots: None,
            floor_back_edges: false,
            sigma_data: Vec::new(),
            data_mean: Vec::new(),
            edm_parts: default_edm_parts(),
        }
    }
}

impl ModelConfig {
    /// The denoiser sizes: the explicit table, else the preset.
    pub fn denoiser_config(&self) -> Result<DenoiserConfig, ConfigError> {
        self.denoiser_config_for(&Encoding::of_version(MODEL_VERSION))
    }

    /// The denoiser sizes of a model with `enc` (version-2 cards' `small` is the
    /// linear-attention network they were trained as).
    pub fn denoiser_config_for(&self, enc: &Encoding) -> Result<DenoiserConfig, ConfigError> {
        let d = match &self.denoiser {
            Some(d) => d.clone(),
            None if enc.legacy_small && self.preset == "small" => DenoiserConfig::small_v2(),
            None => DenoiserConfig::preset(&self.preset).ok_or_else(|| {
                ConfigError::Invalid(format!(
                    "model.preset: expected one of {}, found '{}'",
                    DenoiserConfig::PRESETS.join(", "),
                    self.preset
                ))
            })?,
        };
        d.validate().map_err(ConfigError::Invalid)?;
        if d.relative_geometry && d.kind != DenoiserKind::Transformer {
            return Err(ConfigError::Invalid(
                "model.denoiser.relative_geometry: only the transformer reads pair geometry (set kind = \"transformer\" or relative_geometry = false)".into(),
            ));
        }
        Ok(d)
    }

    /// Object slots of a `room` model with these settings.
    pub fn slots_for(&self, room: RoomType) -> usize {
        self.slots.unwrap_or(room.max_objects())
    }

    /// `slots`, when given: 1 to [`MAX_SLOTS`].
    pub fn check_slots(&self) -> Result<(), ConfigError> {
        match self.slots {
            Some(n) if !(1..=MAX_SLOTS).contains(&n) => {
                Err(ConfigError::Invalid(format!("model.slots: expected 1 to {MAX_SLOTS} object slots, found {n}")))
            }
            _ => Ok(()),
        }
    }

    /// The linear noise schedule's `(steps, β_start, β_end)` (DDPM: 1e-4 → 0.02).
    pub fn schedule_params(&self) -> (usize, f64, f64) {
        (self.diffusion_steps, 1e-4, 0.02)
    }
}

/// `model.json`: what a model folder holds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelCard {
    /// The file kind, [`MODEL_FORMAT`].
    pub format: String,
    /// The card version it was written as, at most [`MODEL_VERSION`]; it fixes the
    /// [`Encoding`] ([`ModelCard::encoding`]).
    pub version: u32,
    /// Short name (`bedroom-uncond`, ...).
    pub name: String,
    /// The room type the model generates.
    pub room_type: RoomType,
    /// The class list in one-hot order (the empty class follows).
    pub classes: Vec<String>,
    /// Object slots per room: the most objects a generated room holds.
    pub slots: usize,
    /// Numbers per slot: 3 + 3 + 2 + (classes + 1) + 32 ([`SlotLayout::dim`]).
    pub dim: usize,
    /// Normalisation bounds of the training rooms, which map positions, sizes,
    /// angles and features to the network's numbers.
    pub bounds: Bounds,
    /// The architecture and diffusion settings.
    pub model: ModelConfig,
    /// Training steps done.
    pub step: u64,
    /// Number of trainable parameters of the network (a record; not checked on
    /// loading).
    pub parameters: i64,
    /// Where the training rooms' object features came from (generated rooms carry it).
    #[serde(default)]
    pub feature_source: hierrel_scene::FeatureSource,
    /// The training configuration (TOML text) for the record.
    #[serde(default)]
    pub training: String,
    /// Sampling-time guidance and settle defaults for this model (absent: the
    /// defaults of [`crate::guidance::GuidanceConfig`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub guidance: Option<crate::guidance::GuidanceConfig>,
    /// Floor-conditioned models: the training rooms' wall classes, each with the median
    /// gap (m) between an instance's back and its wall
    /// (`hierrel_scene::metrics::wall_gaps`), for the sampler's wall snap (empty: no
    /// snap; training writes it, `hierrel model walls` measures it for an older card).
    #[serde(default, skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub walls: std::collections::BTreeMap<String, f32>,
    /// The models these weights were warm-started through (`train.init_from`), oldest
    /// first, each with the steps it had trained itself; [`ModelCard::step`] counts this
    /// model's own run only (empty: trained from scratch, or a card written before the
    /// field).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub warm_starts: Vec<WarmStart>,
}

/// One warm start in a model's history: the model whose weights a run began from and the
/// steps that model's own run had trained.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct WarmStart {
    /// The source model's card name at the time.
    pub name: String,
    /// The source model's own training steps ([`ModelCard::step`]).
    pub steps: u64,
}

impl ModelCard {
    /// Training steps in all: the warm starts' steps and this run's.
    pub fn total_steps(&self) -> u64 {
        self.warm_starts.iter().map(|w| w.steps).sum::<u64>() + self.step
    }

    /// The history a run warm-started from this model carries: this model's warm starts,
    /// then this model itself.
    pub fn warm_start_history(&self) -> Vec<WarmStart> {
        let mut h = self.warm_starts.clone();
        h.push(WarmStart { name: self.name.clone(), steps: self.step });
        h
    }

    /// Parses and checks the card text of `path`: the format and version this build
    /// reads, the class list and slot layout of its room type, the bounds, and the
    /// network sizes. Errors name the file and the field.
    pub fn from_json(path: &Path, text: &str) -> Result<Self, ConfigError> {
        let card: ModelCard = crate::parse_json(path, text)?;
        card.check().map_err(|m| ConfigError::file(path, m))?;
        Ok(card)
    }

    /// Reads and checks the card file `path` ([`ModelCard::from_json`]).
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let text = crate::read_text(path)?;
        Self::from_json(path, &text)
    }

    /// What its version says about the numbers the model works on.
    pub fn encoding(&self) -> Encoding {
        Encoding::of_version(self.version)
    }

    /// The slot layout of a model with this card.
    pub fn layout(&self) -> SlotLayout {
        SlotLayout::new(self.room_type).with_slots(self.slots).with_classes(self.encoding().classes)
    }

    fn check(&self) -> Result<(), String> {
        if self.format != MODEL_FORMAT || self.version > MODEL_VERSION {
            return Err(format!(
                "field 'format'/'version': expected {MODEL_FORMAT} version ≤ {MODEL_VERSION}, found {} version {}",
                self.format, self.version
            ));
        }
        if self.version < 2 && self.model.floor_conditioned {
            return Err(format!(
                "field 'version': a floor-conditioned model of version {} (global floor vector only); this build's floor models (version {MODEL_VERSION}) also read the floor per slot: retrain it",
                self.version
            ));
        }
        let room = self.room_type;
        let expect: Vec<String> = room.classes().iter().map(|c| c.to_string()).collect();
        if self.classes != expect {
            return Err(format!(
                "field 'classes': expected the {} {room} classes of this build, found {:?}",
                expect.len(),
                self.classes
            ));
        }
        self.bounds.validate().map_err(|e| format!("field '{}", e.replacen(':', "':", 1)))?;
        if !(2..=crate::train::MAX_DIFFUSION_STEPS).contains(&self.model.diffusion_steps) {
            return Err(format!(
                "field 'model.diffusion_steps': expected 2 to {}, found {}",
                crate::train::MAX_DIFFUSION_STEPS,
                self.model.diffusion_steps
            ));
        }
        self.model.denoiser_config_for(&self.encoding()).map_err(|e| e.to_string())?;
        self.model.check_slots().map_err(|e| e.to_string())?;
        let layout = SlotLayout::new(room).with_slots(self.model.slots_for(room)).with_classes(self.encoding().classes);
        if (self.slots, self.dim) != (layout.slots, layout.dim()) {
            return Err(format!(
                "fields 'slots'/'dim': a {room} model of this build has {} slots of {} numbers, the card says {} of {}",
                layout.slots,
                layout.dim(),
                self.slots,
                self.dim
            ));
        }
        if let Some(g) = &self.guidance {
            g.validate(self.model.diffusion_steps, self.model.floor_conditioned)?;
        }
        if !self.walls.is_empty() && !self.model.floor_conditioned {
            return Err("field 'walls': only a floor-conditioned model has wall classes".into());
        }
        let (lo, hi) = (-hierrel_scene::metrics::WALL_BEHIND_TOL_M, hierrel_scene::metrics::WALL_DISTANCE_M);
        for (class, gap) in &self.walls {
            if !self.classes.contains(class) {
                return Err(format!("field 'walls': '{class}' is not one of the {room} classes"));
            }
            if !hierrel_scene::metrics::against_wall(*gap as f64) {
                return Err(format!("field 'walls.{class}': expected a gap from {lo} to {hi} m, found {gap}"));
            }
        }
        Ok(())
    }
}
