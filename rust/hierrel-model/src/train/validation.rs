//! The held-out loss: the diffusion loss of a model at fixed noise on the data
//! source's test rooms, beside the same measure on as many of its training rooms.
//! The training log's loss is a new batch, new times and new noise every step; a
//! [`LossProbe`] fixes all three, so two steps of a run, or two models, compare
//! without that noise, and the gap between the held-out and the training probe says
//! when a run learns its training rooms (a floor model's floors name them) rather
//! than the distribution.

use super::*;
use rand::seq::SliceRandom;

/// Entries (room × quarter turn) a probe scores at most, evenly spaced over its rooms.
pub const PROBE_ENTRIES: usize = 256;
/// Diffusion times per entry: the probe's `entries × PROBE_TIMES` samples cover the
/// schedule evenly (stratified), in a seeded order.
pub const PROBE_TIMES: usize = 4;
/// The parts of the schedule [`LossProbe::loss_in_quarter`] splits a probe into.
pub const TIME_QUARTERS: usize = 4;
/// Samples per forward pass.
const PROBE_BATCH: usize = 64;

/// A fixed set of samples (entry, diffusion time, noise) of some rooms.
pub struct LossProbe {
    data: TensorDataset,
    floors: FloorData,
    /// `(entry, t)` per sample.
    samples: Vec<(usize, i64)>,
    seed: u64,
}

/// Per data entry, the floor mask and outline a floor-conditioned model reads.
#[derive(Default)]
pub(super) struct FloorData {
    pub masks: Vec<Vec<u8>>,
    pub outlines: Vec<Vec<[f32; 4]>>,
}

impl FloorData {
    /// The floors of `scenes` in `turns` quarter turns each (the entries of a
    /// [`TensorDataset`] of them); empty for an unconditional `model`.
    pub fn of(model: &LayoutModel, scenes: &[Scene], turns: usize) -> Self {
        let mut f = Self::default();
        if model.floor_conditioned() {
            for s in scenes {
                for k in 0..turns as i32 {
                    let floor = if k == 0 { s.floor.clone() } else { rotate_quarter(s, k).floor };
                    f.masks.push(floor_mask(&floor, model.card.room_type));
                    f.outlines.push(FloorEdges::outline_of(&floor));
                }
            }
        }
        f
    }

    /// The encoder's input for the entries `idx` (`None` for an unconditional model).
    pub fn input(&self, model: &LayoutModel, idx: &[usize]) -> Option<crate::floor::FloorInput> {
        (!self.masks.is_empty()).then(|| {
            let masks: Vec<&[u8]> = idx.iter().map(|&i| self.masks[i].as_slice()).collect();
            let outlines: Vec<&[[f32; 4]]> = idx.iter().map(|&i| self.outlines[i].as_slice()).collect();
            model.floor_input(&masks, &outlines)
        })
    }
}

impl LossProbe {
    /// The probe of `scenes` for `model` (its encoding and bounds), in the four quarter
    /// turns when `rotations`. The same `seed` and entry count give two probes the same
    /// times and noise, so a held-out and a training probe differ only in their rooms.
    pub fn new(model: &LayoutModel, scenes: &[Scene], rotations: bool, seed: u64) -> Result<Self, ModelError> {
        let turns = if rotations { 4 } else { 1 };
        let n = scenes.len() * turns;
        if n == 0 {
            return Err(ModelError::Invalid("data: a loss probe needs at least one room".into()));
        }
        let picks: Vec<usize> = if n <= PROBE_ENTRIES {
            (0..n).collect()
        } else {
            (0..PROBE_ENTRIES).map(|i| i * n / PROBE_ENTRIES).collect()
        };
        // Only the picked entries (room × quarter turn, in the order a rotated
        // TensorDataset lists them) are encoded and rasterised.
        let entries: Vec<Scene> = picks
            .iter()
            .map(|&e| {
                let (s, k) = (&scenes[e / turns], (e % turns) as i32);
                if k == 0 {
                    s.clone()
                } else {
                    rotate_quarter(s, k)
                }
            })
            .collect();
        let refs: Vec<&Scene> = entries.iter().collect();
        let data = TensorDataset::from_scenes(&refs, model.layout, model.card.bounds.clone(), false)
            .map_err(|e| ModelError::Invalid(format!("data: {e}")))?;
        let floors = FloorData::of(model, &entries, 1);
        let total = picks.len() * PROBE_TIMES;
        let mut order: Vec<usize> = (0..total).collect();
        order.shuffle(&mut rand_chacha::ChaCha8Rng::seed_from_u64(seed));
        let steps = model.schedule.steps() as f64;
        let samples = order
            .iter()
            .enumerate()
            .map(|(j, &o)| (j / PROBE_TIMES, (((o as f64 + 0.5) / total as f64) * steps) as i64))
            .collect();
        Ok(Self { data, floors, samples, seed })
    }

    /// Samples the probe scores.
    pub fn len(&self) -> usize {
        self.samples.len()
    }

    /// True when the probe has no sample (never: [`LossProbe::new`] refuses no rooms).
    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }

    /// The diffusion term of `model` on the probe, weighted as `p` weights it in
    /// training (`train.snr_weight_clip`, `train.diffusion_loss`). A floor model reads
    /// the floor under its own first estimate of x0, as sampling does after its first
    /// step; position jitter is training-time noise and is left out.
    pub fn loss(&self, model: &LayoutModel, p: &TrainParams) -> f64 {
        self.loss_of(model, p, &self.samples)
    }

    /// The same over the samples whose diffusion time lies in quarter `q` of the
    /// schedule (0: the quarter nearest the data, 3: nearest pure noise): where in the
    /// denoising a model generalises or has learnt its training rooms.
    pub fn loss_in_quarter(&self, model: &LayoutModel, p: &TrainParams, q: usize) -> f64 {
        let steps = model.schedule.steps() as i64;
        let kept: Vec<(usize, i64)> =
            self.samples.iter().copied().filter(|s| (s.1 * TIME_QUARTERS as i64 / steps) as usize == q).collect();
        self.loss_of(model, p, &kept)
    }

    fn loss_of(&self, model: &LayoutModel, p: &TrainParams, samples: &[(usize, i64)]) -> f64 {
        if samples.is_empty() {
            return f64::NAN;
        }
        let device = model.device();
        let pred = model.prediction();
        tch::no_grad(|| {
            let mut sum = 0.0;
            for (k, chunk) in samples.chunks(PROBE_BATCH).enumerate() {
                let idx: Vec<usize> = chunk.iter().map(|s| s.0).collect();
                let t: Vec<i64> = chunk.iter().map(|s| s.1).collect();
                let t = Tensor::from_slice(&t).to_device(device);
                let b = model_batch(model, &self.data, &idx, device);
                let noise = NoiseSource::new(self.seed.wrapping_add(k as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15))
                    .randn(&b.x.size(), device);
                let xt = model.schedule.add_noise(&b.x, &noise, &t);
                let floor = self.floors.input(model, &idx);
                let first = (floor.is_some() && model.encoding().floor_under_x0).then(|| {
                    let o = model.forward(&xt, &t, floor.as_ref());
                    let clip = model.encoding().x0_clip;
                    model.schedule.x0_from(&xt, &o, &t, pred).clamp(-clip, clip)
                });
                let out = model.forward_at(&xt, &t, floor.as_ref(), first.as_ref());
                let target = model.schedule.target(&b.x, &noise, &t, pred);
                sum += diffusion_term(model, &out, &target, &t, p).double_value(&[]) * chunk.len() as f64;
            }
            sum / samples.len() as f64
        })
    }
}

/// One line of `validation.jsonl`: the sampling model's loss on the two probes.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ValidationLog {
    /// Steps done when measured (0: before the first).
    pub step: u64,
    /// The diffusion term on the held-out (test) rooms.
    pub held_out: f64,
    /// The same on as many training rooms, at the same times and noise.
    pub training: f64,
}

impl ValidationLog {
    /// How much higher the held-out loss is than the training rooms', relative.
    pub fn gap(&self) -> f64 {
        self.held_out / self.training.max(f64::MIN_POSITIVE) - 1.0
    }
}

/// The held-out probe and the training probe of a run, from the same seed.
pub struct Validation {
    /// The data source's test rooms.
    pub held_out: LossProbe,
    /// As many of the training rooms.
    pub training: LossProbe,
}

/// Seed of every run's probes: fixed, so the runs of a study share them.
pub const PROBE_SEED: u64 = 0x005E_ED0F_7E57;

impl Validation {
    /// The probes of a model trained on `train` with `test` held out.
    pub fn new(model: &LayoutModel, train: &[Scene], test: &[Scene], rotations: bool) -> Result<Self, ModelError> {
        Ok(Self {
            held_out: LossProbe::new(model, test, rotations, PROBE_SEED)?,
            training: LossProbe::new(model, train, rotations, PROBE_SEED)?,
        })
    }

    /// The probes of the model a training configuration describes, from its data source
    /// (`config_dir` resolves a relative `data.dataset`); an error naming the source
    /// when it holds no test rooms.
    pub fn of_config(model: &LayoutModel, cfg: &TrainConfig, config_dir: &Path) -> Result<Self, ModelError> {
        let src = data_source(cfg, config_dir);
        let (train, test) = src.split_rooms(cfg.data.room).map_err(data_error)?;
        if test.is_empty() {
            return Err(ModelError::Invalid(format!(
                "{} holds no held-out (test) {} rooms to measure a held-out loss on (data.test_fraction is 0, or the data set has no test split)",
                src.describe(),
                cfg.data.room
            )));
        }
        Self::new(model, &train, &test, cfg.data.rotations)
    }

    /// `(held_out, training)` per quarter of the schedule, the clean end first.
    pub fn measure_by_quarter(&self, model: &LayoutModel, p: &TrainParams) -> Vec<(f64, f64)> {
        (0..TIME_QUARTERS)
            .map(|q| (self.held_out.loss_in_quarter(model, p, q), self.training.loss_in_quarter(model, p, q)))
            .collect()
    }

    /// Measures `model` after `step` steps.
    pub fn measure(&self, model: &LayoutModel, p: &TrainParams, step: u64) -> ValidationLog {
        ValidationLog { step, held_out: self.held_out.loss(model, p), training: self.training.loss(model, p) }
    }
}

/// Reads `validation.jsonl` (missing: none; lines cut by a kill are skipped).
pub fn read_validation(path: &Path) -> Result<Vec<ValidationLog>, ModelError> {
    if !path.exists() {
        return Ok(Vec::new());
    }
    let text = std::fs::read_to_string(path).map_err(io(path))?;
    Ok(text.lines().filter_map(|l| serde_json::from_str(l).ok()).collect())
}

/// The text of `validation.jsonl` with only the lines of steps up to `step`.
pub fn validation_up_to(path: &Path, step: u64) -> Result<String, ModelError> {
    Ok(super::log::lines_up_to(read_validation(path)?, |r| r.step, step))
}
