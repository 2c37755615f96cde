//! A trained layout model: the denoiser (and floor encoder when floor-conditioned)
//! with everything needed to use it — room type, class list, slot layout,
//! normalisation bounds, noise schedule and prediction type — saved as a model
//! folder: `model.safetensors` (weights) beside `model.json` (the card).

use crate::denoiser::{parameter_count, Denoiser, DenoiserConfig, DenoiserKind};
use crate::diffusion::{NoiseSchedule, Prediction};
use crate::floor::{FloorEncoder, FloorFrame, FLOOR_RES};
use hierrel_data::dataset::{Bounds, ClassCode, SlotLayout};
use hierrel_scene::io::atomic_write;
use hierrel_scene::RoomType;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use tch::{nn, Device, Kind, Tensor};

pub const MODEL_FORMAT: &str = "hierrel.model";
/// 2: floor-conditioned models have the per-slot floor context (version-1 floor
/// models, with the global floor vector only, must be retrained; unconditional
/// version-1 models load as they are).
/// 3: classes are coded ±1, `x̄0` is clamped to ±1 when sampling, the `small` preset
/// has full attention at every level, and floor models read the floor under the
/// `x̄0` estimate (see [`Encoding`]). Version-2 models load and sample as they were
/// trained.
pub const MODEL_VERSION: u32 = 3;

/// What a card's version says about the numbers a model works on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Encoding {
    pub classes: ClassCode,
    /// `x̄0` is clamped to `±x0_clip` at every sampling step.
    pub x0_clip: f64,
    /// The floor encoder samples its per-slot features under the `x̄0` estimate
    /// (self-conditioning) instead of the noisy `x_t`.
    pub floor_under_x0: bool,
    /// `small` means the version-2 network (linear attention on its levels).
    pub legacy_small: bool,
}

impl Encoding {
    pub fn of_version(version: u32) -> Self {
        if version >= 3 {
            Self { classes: ClassCode::Signed, x0_clip: 1.0, floor_under_x0: true, legacy_small: false }
        } else {
            Self { classes: ClassCode::Binary, x0_clip: 3.0, floor_under_x0: false, legacy_small: true }
        }
    }
}
pub const WEIGHTS_FILE: &str = "model.safetensors";
pub const CARD_FILE: &str = "model.json";

/// Errors of loading, saving and using models; each names the file and what was
/// expected.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    #[error("{path}: {message}")]
    File { path: PathBuf, message: String },
    #[error("{0}")]
    Invalid(String),
    #[error(transparent)]
    Torch(#[from] tch::TchError),
    #[error(transparent)]
    Io(#[from] hierrel_scene::io::IoError),
}

impl ModelError {
    pub fn file(path: &Path, message: impl Into<String>) -> Self {
        ModelError::File { path: path.to_path_buf(), message: message.into() }
    }
}

/// The architecture and diffusion settings of a model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelConfig {
    /// Denoiser preset (`small`, `wide`, `transformer`, `relational` or `paper`); `denoiser`
    /// overrides it when given.
    #[serde(default = "default_preset")]
    pub preset: String,
    #[serde(default)]
    pub denoiser: Option<DenoiserConfig>,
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
    /// see [`crate::generate`]).
    #[serde(default = "default_true")]
    pub diffuse_features: bool,
}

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
        }
    }
}

impl ModelConfig {
    /// The denoiser sizes: the explicit table, else the preset.
    pub fn denoiser_config(&self) -> Result<DenoiserConfig, ModelError> {
        self.denoiser_config_for(&Encoding::of_version(MODEL_VERSION))
    }

    /// The denoiser sizes of a model with `enc` (version-2 cards' `small` is the
    /// linear-attention network they were trained as).
    pub fn denoiser_config_for(&self, enc: &Encoding) -> Result<DenoiserConfig, ModelError> {
        let d = match &self.denoiser {
            Some(d) => d.clone(),
            None if enc.legacy_small && self.preset == "small" => DenoiserConfig::small_v2(),
            None => DenoiserConfig::preset(&self.preset).ok_or_else(|| {
                ModelError::Invalid(format!(
                    "model.preset: expected one of {}, found '{}'",
                    DenoiserConfig::PRESETS.join(", "),
                    self.preset
                ))
            })?,
        };
        d.validate().map_err(ModelError::Invalid)?;
        if d.relative_geometry && d.kind != DenoiserKind::Transformer {
            return Err(ModelError::Invalid(
                "model.denoiser.relative_geometry: only the transformer reads pair geometry (set kind = \"transformer\" or relative_geometry = false)".into(),
            ));
        }
        Ok(d)
    }

    pub fn schedule(&self) -> NoiseSchedule {
        NoiseSchedule::linear(self.diffusion_steps, 1e-4, 0.02)
    }
}

/// `model.json`: what a model folder holds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelCard {
    pub format: String,
    pub version: u32,
    /// Short name (`bedroom-uncond`, ...).
    pub name: String,
    pub room_type: RoomType,
    /// The class list in one-hot order (the empty class follows).
    pub classes: Vec<String>,
    pub slots: usize,
    pub dim: usize,
    pub bounds: Bounds,
    pub model: ModelConfig,
    /// Training steps done.
    pub step: u64,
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
}

/// A denoiser with its card, on a device.
pub struct LayoutModel {
    pub vs: nn::VarStore,
    pub net: Denoiser,
    pub floor: Option<FloorEncoder>,
    pub card: ModelCard,
    pub schedule: NoiseSchedule,
    pub layout: SlotLayout,
}

impl LayoutModel {
    /// A freshly initialised model whose weights depend only on `seed`: libtorch's
    /// generator is global, so seeding and initialising happen under one lock (other
    /// threads creating models cannot draw from it in between).
    pub fn new_seeded(
        name: &str,
        room: RoomType,
        bounds: Bounds,
        cfg: &ModelConfig,
        device: Device,
        seed: u64,
    ) -> Result<Self, ModelError> {
        static INIT: std::sync::Mutex<()> = std::sync::Mutex::new(());
        let _guard = INIT.lock().unwrap_or_else(|e| e.into_inner());
        tch::manual_seed(seed as i64);
        Self::new(name, room, bounds, cfg, device)
    }

    /// A freshly initialised model (weights from libtorch's global generator; see
    /// [`LayoutModel::new_seeded`] for a reproducible start).
    pub fn new(
        name: &str,
        room: RoomType,
        bounds: Bounds,
        cfg: &ModelConfig,
        device: Device,
    ) -> Result<Self, ModelError> {
        Self::build(name, room, bounds, cfg, device, MODEL_VERSION)
    }

    fn build(
        name: &str,
        room: RoomType,
        bounds: Bounds,
        cfg: &ModelConfig,
        device: Device,
        version: u32,
    ) -> Result<Self, ModelError> {
        let enc = Encoding::of_version(version);
        if cfg.diffusion_steps < 2 {
            return Err(ModelError::Invalid(format!(
                "model.diffusion_steps: expected at least 2, found {}",
                cfg.diffusion_steps
            )));
        }
        let dcfg = cfg.denoiser_config_for(&enc)?;
        if dcfg.base % dcfg.heads != 0 || dcfg.base % dcfg.groups.max(1) != 0 || dcfg.mults.is_empty() {
            return Err(ModelError::Invalid(format!(
                "model.denoiser: base ({}) must be a multiple of heads ({}) and groups ({}), with at least one level",
                dcfg.base, dcfg.heads, dcfg.groups
            )));
        }
        let layout = SlotLayout::new(room).with_classes(enc.classes);
        let vs = nn::VarStore::new(device);
        let net = Denoiser::new(&(vs.root() / "denoiser"), layout, &dcfg);
        let (global, slot) = net.context_dims();
        let frame = FloorFrame::new(&bounds, room);
        let floor = cfg.floor_conditioned.then(|| FloorEncoder::new(vs.root() / "floor", global, slot, frame));
        let card = ModelCard {
            format: MODEL_FORMAT.into(),
            version,
            name: name.into(),
            room_type: room,
            classes: room.classes().iter().map(|c| c.to_string()).collect(),
            slots: layout.slots,
            dim: layout.dim(),
            bounds,
            model: cfg.clone(),
            step: 0,
            parameters: parameter_count(&vs),
            feature_source: Default::default(),
            training: String::new(),
            guidance: None,
        };
        Ok(Self { vs, net, floor, schedule: cfg.schedule(), layout, card })
    }

    pub fn floor_conditioned(&self) -> bool {
        self.floor.is_some()
    }

    pub fn prediction(&self) -> Prediction {
        self.card.model.prediction
    }

    /// What this model's card version says about its numbers.
    pub fn encoding(&self) -> Encoding {
        Encoding::of_version(self.card.version)
    }

    pub fn device(&self) -> Device {
        self.vs.device()
    }

    /// Network output for `x_t` at steps `t`, with floor masks `[B, 1, 64, 64]` for a
    /// floor-conditioned model (reading the floor under `x_t`).
    pub fn forward(&self, x: &Tensor, t: &Tensor, floor: Option<&Tensor>) -> Tensor {
        self.forward_at(x, t, floor, None)
    }

    /// [`LayoutModel::forward`] with the layout estimate `x0_hat` (`[B, S, D]`, clamped)
    /// the floor encoder reads the floor under, for version-3 floor models (the
    /// sampler's previous `x̄0`; in training, the model's own first estimate half of
    /// the time). `None`, or an older model: under `x_t`.
    pub fn forward_at(&self, x: &Tensor, t: &Tensor, floor: Option<&Tensor>, x0_hat: Option<&Tensor>) -> Tensor {
        let ctx = match (&self.floor, floor) {
            (Some(enc), Some(m)) => {
                let at = x0_hat.filter(|_| self.encoding().floor_under_x0).unwrap_or(x);
                Some(enc.forward(m, at))
            }
            _ => None,
        };
        self.net.forward(x, t, ctx.as_ref())
    }

    /// Writes `model.safetensors` and `model.json` into `dir` (each atomically; the
    /// card last, so a card always describes complete weights). With `half`, the
    /// weights are stored as float16 (the shipped models), read back as float32.
    pub fn save(&self, dir: &Path, half: bool) -> Result<(), ModelError> {
        std::fs::create_dir_all(dir).map_err(|e| ModelError::file(dir, e.to_string()))?;
        let weights = dir.join(WEIGHTS_FILE);
        let tmp = dir.join(format!(".{WEIGHTS_FILE}.tmp"));
        let mut named: Vec<(String, Tensor)> = self.vs.variables().into_iter().collect();
        named.sort_by(|a, b| a.0.cmp(&b.0));
        let named: Vec<(String, Tensor)> = named
            .into_iter()
            .map(|(n, t)| (n, if half { t.to_kind(Kind::Half) } else { t.shallow_clone() }.to_device(Device::Cpu)))
            .collect();
        Tensor::write_safetensors(&named, &tmp)?;
        std::fs::rename(&tmp, &weights).map_err(|e| ModelError::file(&weights, e.to_string()))?;
        let card = serde_json::to_string_pretty(&self.card).map_err(|e| ModelError::Invalid(e.to_string()))?;
        atomic_write(&dir.join(CARD_FILE), card.as_bytes())?;
        Ok(())
    }

    /// Loads a model folder (`model.json` + `model.safetensors`), or a training run
    /// folder (its `checkpoint/`).
    pub fn load(path: &Path, device: Device) -> Result<Self, ModelError> {
        let dir = if path.join(CARD_FILE).is_file() { path.to_path_buf() } else { path.join("checkpoint") };
        let card_path = dir.join(CARD_FILE);
        if !card_path.is_file() {
            return Err(ModelError::file(
                path,
                format!(
                    "not a model folder: expected {CARD_FILE} and {WEIGHTS_FILE} (or a training run with checkpoint/)"
                ),
            ));
        }
        let text = std::fs::read_to_string(&card_path).map_err(|e| ModelError::file(&card_path, e.to_string()))?;
        let de = &mut serde_json::Deserializer::from_str(&text);
        let card: ModelCard = serde_path_to_error::deserialize(de)
            .map_err(|e| ModelError::file(&card_path, format!("field '{}': {}", e.path(), e.inner())))?;
        if card.format != MODEL_FORMAT || card.version > MODEL_VERSION {
            return Err(ModelError::file(
                &card_path,
                format!(
                    "field 'format'/'version': expected {MODEL_FORMAT} version ≤ {MODEL_VERSION}, found {} version {}",
                    card.format, card.version
                ),
            ));
        }
        if card.version < 2 && card.model.floor_conditioned {
            return Err(ModelError::file(
                &card_path,
                format!(
                    "field 'version': a floor-conditioned model of version {} (global floor vector only); this build's floor models (version {MODEL_VERSION}) also read the floor per slot: retrain it",
                    card.version
                ),
            ));
        }
        let room = card.room_type;
        let expect: Vec<String> = room.classes().iter().map(|c| c.to_string()).collect();
        if card.classes != expect {
            return Err(ModelError::file(
                &card_path,
                format!(
                    "field 'classes': expected the {} {room} classes of this build, found {:?}",
                    expect.len(),
                    card.classes
                ),
            ));
        }
        card.bounds
            .validate()
            .map_err(|e| ModelError::file(&card_path, format!("field '{}", e.replacen(':', "':", 1))))?;
        let mut m = Self::build(&card.name, room, card.bounds.clone(), &card.model, device, card.version)
            .map_err(|e| ModelError::file(&card_path, e.to_string()))?;
        if (card.slots, card.dim) != (m.layout.slots, m.layout.dim()) {
            return Err(ModelError::file(
                &card_path,
                format!(
                    "fields 'slots'/'dim': a {room} model of this build has {} slots of {} numbers, the card says {} of {}",
                    m.layout.slots,
                    m.layout.dim(),
                    card.slots,
                    card.dim
                ),
            ));
        }
        let weights = dir.join(WEIGHTS_FILE);
        let tensors = Tensor::read_safetensors(&weights).map_err(|e| ModelError::file(&weights, e.to_string()))?;
        let mut vars = m.vs.variables();
        let n_expected = vars.len();
        let mut seen = 0;
        tch::no_grad(|| -> Result<(), ModelError> {
            for (name, t) in &tensors {
                let Some(v) = vars.get_mut(name) else {
                    return Err(ModelError::file(
                        &weights,
                        format!("unexpected tensor '{name}' for this architecture"),
                    ));
                };
                if v.size() != t.size() {
                    return Err(ModelError::file(
                        &weights,
                        format!("tensor '{name}': expected shape {:?}, found {:?}", v.size(), t.size()),
                    ));
                }
                v.copy_(&t.to_kind(Kind::Float).to_device(device));
                seen += 1;
            }
            Ok(())
        })?;
        if seen != n_expected {
            let mut missing: Vec<&String> = vars.keys().filter(|n| !tensors.iter().any(|(t, _)| t == *n)).collect();
            missing.sort();
            return Err(ModelError::file(
                &weights,
                format!("expected {n_expected} tensors, found {seen}; missing {missing:?}"),
            ));
        }
        m.card = ModelCard { parameters: parameter_count(&m.vs), ..card };
        Ok(m)
    }

    /// Copies every tensor of `src` whose name and shape match into this model
    /// (warm start); returns how many were copied. The bounds must be equal.
    pub fn copy_matching(&mut self, src: &LayoutModel) -> Result<usize, String> {
        if src.encoding() != self.encoding() {
            return Err(format!(
                "train.init_from: model '{}' is model version {} and this run builds version {}: their numbers differ (class code, clamp, attention), so its weights do not carry over; train the source again with this build or start from scratch",
                src.card.name, src.card.version, self.card.version
            ));
        }
        if src.card.room_type != self.card.room_type {
            return Err(format!(
                "train.init_from: model '{}' is a {} model, this run trains {}",
                src.card.name, src.card.room_type, self.card.room_type
            ));
        }
        if src.card.bounds != self.card.bounds {
            return Err(format!(
                "train.init_from: model '{}' was trained on other data: its normalisation bounds differ from this run's ({:?} vs {:?})",
                src.card.name, src.card.bounds.translations, self.card.bounds.translations
            ));
        }
        let theirs = src.vs.variables();
        let mut n = 0;
        tch::no_grad(|| {
            for (name, mut v) in self.vs.variables() {
                if let Some(t) = theirs.get(&name).filter(|t| t.size() == v.size()) {
                    v.copy_(t);
                    n += 1;
                }
            }
        });
        Ok(n)
    }

    /// The floor masks of `floors` as a `[B, 1, 64, 64]` float tensor on the model's device.
    pub fn floor_tensor(&self, masks: &[Vec<u8>]) -> Tensor {
        let flat: Vec<u8> = masks.iter().flatten().copied().collect();
        let r = FLOOR_RES as i64;
        Tensor::from_slice(&flat).view([masks.len() as i64, 1, r, r]).to_kind(Kind::Float).to_device(self.device())
    }
}

/// Folders searched for a model given by name: `$HIERREL_MODELS`, `./assets/models`,
/// and `assets/models` above the running executable (a cargo `target/` build).
pub fn model_search_path() -> Vec<PathBuf> {
    let mut out = Vec::new();
    if let Some(p) = std::env::var_os("HIERREL_MODELS") {
        out.extend(std::env::split_paths(&p));
    }
    out.push(PathBuf::from("assets/models"));
    if let Ok(exe) = std::env::current_exe() {
        for dir in exe.ancestors().skip(1).take(4) {
            out.push(dir.join("assets/models"));
        }
    }
    out
}

/// A model folder from a path or a shipped model's name.
pub fn resolve_model(name_or_path: &str) -> Result<PathBuf, ModelError> {
    let p = Path::new(name_or_path);
    if p.exists() {
        return Ok(p.to_path_buf());
    }
    let search = model_search_path();
    for dir in &search {
        let c = dir.join(name_or_path);
        if c.join(CARD_FILE).is_file() {
            return Ok(c);
        }
    }
    let known: std::collections::BTreeSet<String> = search
        .iter()
        .filter_map(|d| std::fs::read_dir(d).ok())
        .flatten()
        .filter_map(|e| e.ok())
        .filter(|e| e.path().join(CARD_FILE).is_file())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    let known: Vec<String> = known.into_iter().collect();
    Err(ModelError::file(
        p,
        format!(
            "no such model folder, and no shipped model of that name (known: {})",
            if known.is_empty() { "none found".into() } else { known.join(", ") }
        ),
    ))
}
