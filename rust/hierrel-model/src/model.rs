//! A trained layout model: the denoiser (and floor encoder when floor-conditioned)
//! with everything needed to use it — room type, class list, slot layout,
//! normalisation bounds, noise schedule and prediction type — saved as a model
//! folder: `model.safetensors` (weights) beside `model.json` (the card).

use crate::denoiser::{parameter_count, Denoiser};
use crate::diffusion::{NoiseSchedule, Prediction};
use crate::floor::{FloorEdges, FloorEncoder, FloorFrame, FloorInput, FLOOR_RES};
use hierrel_config::ConfigError;
use hierrel_data::dataset::{Bounds, SlotLayout};
use hierrel_scene::io::atomic_write;
use hierrel_scene::RoomType;
use std::path::{Path, PathBuf};
use tch::{nn, Device, Kind, Tensor};

/// The floor encoder's variable path: its tensors are `floor.c1.weight`, ...
pub const FLOOR_ENCODER: &str = "floor";

pub use hierrel_config::model::{
    Encoding, ModelCard, ModelConfig, CARD_FILE, MIN_SIGMA_DATA, MODEL_FORMAT, MODEL_VERSION, WEIGHTS_FILE,
};

/// Errors of loading, saving and using models; each names the file and what was
/// expected.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    /// A model, card, weights or configuration file is missing or wrong.
    #[error("{path}: {message}")]
    File {
        /// The file (or folder) concerned.
        path: PathBuf,
        /// What was expected and what was found, naming the field where there is one.
        message: String,
    },
    /// A request or configuration is invalid; the message names the field.
    #[error("{0}")]
    Invalid(String),
    /// libtorch failed.
    #[error(transparent)]
    Torch(#[from] tch::TchError),
    /// Reading or writing a file failed.
    #[error(transparent)]
    Io(#[from] hierrel_scene::io::IoError),
}

/// A configuration, card or header error is a model error of the same shape.
impl From<ConfigError> for ModelError {
    fn from(e: ConfigError) -> Self {
        match e {
            ConfigError::File { path, message } => ModelError::File { path, message },
            ConfigError::Invalid(m) => ModelError::Invalid(m),
        }
    }
}

impl ModelError {
    /// A [`ModelError::File`] for `path`.
    pub fn file(path: &Path, message: impl Into<String>) -> Self {
        ModelError::File { path: path.to_path_buf(), message: message.into() }
    }
}

/// A denoiser with its card, on a device.
pub struct LayoutModel {
    /// Every weight (the denoiser under `denoiser`, the floor encoder under `floor`),
    /// on the model's device.
    pub vs: nn::VarStore,
    /// The denoising network.
    pub net: Denoiser,
    /// The floor-plan encoder; `None` for an unconditional model.
    pub floor: Option<FloorEncoder>,
    /// The model card (`model.json`): room type, classes, bounds, configuration, step.
    pub card: ModelCard,
    /// The noise schedule the card's configuration names.
    pub schedule: NoiseSchedule,
    /// The slot layout (slots, classes, width `dim`) the network reads and writes.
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
        Self::new_of_version(name, room, bounds, cfg, device, MODEL_VERSION)
    }

    /// A freshly initialised model of card `version` (1 to [`MODEL_VERSION`]), with
    /// that version's encoding and network: [`LayoutModel::new`] at this build's
    /// version, or what an older build made (for checking that such models still
    /// load and sample).
    pub fn new_of_version(
        name: &str,
        room: RoomType,
        bounds: Bounds,
        cfg: &ModelConfig,
        device: Device,
        version: u32,
    ) -> Result<Self, ModelError> {
        if !(1..=MODEL_VERSION).contains(&version) {
            return Err(ModelError::Invalid(format!("model version: expected 1 to {MODEL_VERSION}, found {version}")));
        }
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
        cfg.check_slots()?;
        if cfg.floor_back_edges && !(cfg.floor_conditioned && enc.floor_walls_exact) {
            return Err(ModelError::Invalid(format!(
                "model.floor_back_edges: expected a floor-conditioned model of version 4 or later (it reads the walls from the outline), found floor_conditioned = {} at version {version}",
                cfg.floor_conditioned
            )));
        }
        let layout = SlotLayout::new(room).with_slots(cfg.slots_for(room)).with_classes(enc.classes);
        let sd = &cfg.sigma_data;
        if !sd.is_empty()
            && (sd.len() != layout.dim() || sd.iter().any(|s| !(s.is_finite() && (*s == 0.0 || *s >= MIN_SIGMA_DATA))))
        {
            return Err(ModelError::Invalid(format!(
                "model.sigma_data: expected {} per-channel data scales, each 0 (predicted as x0) or at least {MIN_SIGMA_DATA} (training writes them for model.prediction = \"edm\"), found {} values",
                layout.dim(),
                sd.len()
            )));
        }
        let mu = &cfg.data_mean;
        if !mu.is_empty() && (mu.len() != layout.dim() || mu.iter().any(|m| !m.is_finite())) {
            return Err(ModelError::Invalid(format!(
                "model.data_mean: expected {} finite per-channel means (training writes them for model.prediction = \"edm\"), found {} values",
                layout.dim(),
                mu.len()
            )));
        }
        let vs = nn::VarStore::new(device);
        let net = Denoiser::new(&(vs.root() / "denoiser"), layout, &dcfg);
        let (global, slot) = net.context_dims();
        let frame = FloorFrame::new(&bounds, room);
        let floor = cfg.floor_conditioned.then(|| {
            let backs = cfg.floor_back_edges.then(|| bounds.clone());
            FloorEncoder::new(vs.root() / FLOOR_ENCODER, global, slot, frame, enc.floor_walls_exact, backs)
        });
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
            walls: Default::default(),
            warm_starts: Vec::new(),
        };
        Ok(Self { vs, net, floor, schedule: NoiseSchedule::of_model(cfg), layout, card })
    }

    /// True when the model takes a floor plan (it has a floor encoder).
    pub fn floor_conditioned(&self) -> bool {
        self.floor.is_some()
    }

    /// What the network predicts (ε, v or `x0`), from the card.
    pub fn prediction(&self) -> Prediction {
        self.card.model.prediction
    }

    /// What this model's card version says about its numbers.
    pub fn encoding(&self) -> Encoding {
        Encoding::of_version(self.card.version)
    }

    /// The device the weights live on.
    pub fn device(&self) -> Device {
        self.vs.device()
    }

    /// Network output for `x_t` at steps `t`, with the floors ([`LayoutModel::floor_input`])
    /// for a floor-conditioned model (reading the floor under `x_t`).
    pub fn forward(&self, x: &Tensor, t: &Tensor, floor: Option<&FloorInput>) -> Tensor {
        self.forward_at(x, t, floor, None)
    }

    /// [`LayoutModel::forward`] with the layout estimate `x0_hat` (`[B, S, D]`, clamped)
    /// the floor encoder reads the floor under, for version-3 floor models (the
    /// sampler's previous `x̄0`; in training, the model's own first estimate half of
    /// the time). `None`, or an older model: under `x_t`.
    pub fn forward_at(&self, x: &Tensor, t: &Tensor, floor: Option<&FloorInput>, x0_hat: Option<&Tensor>) -> Tensor {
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
        let card = ModelCard::load(&card_path)?;
        if card.model.prediction == Prediction::Edm && card.model.sigma_data.is_empty() {
            return Err(ModelError::file(
                &card_path,
                "field 'model.sigma_data': an edm model needs the data scale of every channel it was trained with; the card has none",
            ));
        }
        let room = card.room_type;
        let mut m = Self::new_of_version(&card.name, room, card.bounds.clone(), &card.model, device, card.version)
            .map_err(|e| ModelError::file(&card_path, e.to_string()))?;
        let weights = dir.join(WEIGHTS_FILE);
        let tensors = crate::tensors::read_safetensors(&weights, true)?;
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
    /// (warm start); returns how many were copied. The bounds must be equal, and
    /// the prediction target too unless `retarget` (`train.init_retarget`) allows
    /// a change.
    pub fn copy_matching(&mut self, src: &LayoutModel, retarget: bool) -> Result<usize, String> {
        let (theirs, ours) = (src.encoding(), self.encoding());
        if !theirs.same_network(&ours) {
            return Err(format!(
                "train.init_from: model '{}' is model version {} and this run builds version {}: their numbers differ (class code, clamp, attention), so its weights do not carry over; train the source again with this build or start from scratch",
                src.card.name, src.card.version, self.card.version
            ));
        }
        if src.floor_conditioned() && self.floor_conditioned() && !theirs.same_floor_reading(&ours) {
            return Err(format!(
                "train.init_from: floor model '{}' is model version {} and this run builds version {}: their floor encoders read the floor differently (version 4 reads the walls from the outline), so its floor weights do not carry over; warm-start from an unconditional model (the floor encoder starts at zero) or train the source again with this build",
                src.card.name, src.card.version, self.card.version
            ));
        }
        if src.floor_conditioned()
            && self.floor_conditioned()
            && src.card.model.floor_back_edges != self.card.model.floor_back_edges
        {
            return Err(format!(
                "train.init_from: floor model '{}' has model.floor_back_edges = {} and this run {}: their floor encoders read different inputs, so its floor weights do not carry over; warm-start from an unconditional model (the floor encoder starts at zero)",
                src.card.name, src.card.model.floor_back_edges, self.card.model.floor_back_edges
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
        if let Some(e) = warm_start_target_error(&src.card, self.card.model.prediction, retarget) {
            return Err(e);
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

    /// A batch's floors for the floor encoder, on the model's device: the masks
    /// ([`crate::floor::floor_mask`]) as a `[B, 1, 64, 64]` float tensor and the
    /// outlines ([`FloorEdges::outline_of`]), room by room.
    pub fn floor_input(&self, masks: &[&[u8]], outlines: &[&[[f32; 4]]]) -> FloorInput {
        let flat: Vec<u8> = masks.iter().flat_map(|m| m.iter().copied()).collect();
        let r = FLOOR_RES as i64;
        let masks =
            Tensor::from_slice(&flat).view([masks.len() as i64, 1, r, r]).to_kind(Kind::Float).to_device(self.device());
        FloorInput { masks, outlines: FloorEdges::new(outlines, self.device()) }
    }
}

/// Why a warm start from the model of `src` into a run that predicts `ours` is
/// refused: the two predict different targets and `retarget` (`train.init_retarget`)
/// does not allow the change. `None` when it may go ahead.
pub fn warm_start_target_error(src: &ModelCard, ours: Prediction, retarget: bool) -> Option<String> {
    let theirs = src.model.prediction;
    (theirs != ours && !retarget).then(|| {
        format!(
            "train.init_from: model '{}' predicts {theirs} and this run's model.prediction is {ours}: its output head was trained for the other target; point init_from at a {ours} model, or set train.init_retarget = true to change the target deliberately (the head relearns during the warm-up)",
            src.name
        )
    })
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
