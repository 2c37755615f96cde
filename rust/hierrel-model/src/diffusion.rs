//! Noise schedules and samplers, kept apart from any network (as in HF diffusers).
//!
//! [`NoiseSchedule`] holds `β_t` and `ᾱ_t = Π(1 − β_i)` and does the forward process
//! and the `x̄0` recovery for ε- and v-prediction. [`Sampler`]s turn a denoiser into
//! samples: ancestral [`Ddpm`] over all steps (the paper's) and [`Ddim`] over a
//! chosen number of steps. [`sample`] runs the reverse process for any denoiser,
//! with replacement inpainting of known values (scene completion, rearrangement).

use rand::{Rng, SeedableRng};
use tch::{Device, Kind, Tensor};

/// Gaussian noise from a seeded ChaCha8 stream, independent of libtorch's global
/// generator (so sampling is deterministic by seed across threads and devices).
pub struct NoiseSource {
    rng: rand_chacha::ChaCha8Rng,
}

impl NoiseSource {
    pub fn new(seed: u64) -> Self {
        Self { rng: rand_chacha::ChaCha8Rng::seed_from_u64(seed) }
    }

    /// Standard normal samples of `shape` (Box–Muller), as f32 on `device`.
    pub fn randn(&mut self, shape: &[i64], device: Device) -> Tensor {
        let n: i64 = shape.iter().product();
        let mut v = Vec::with_capacity(n as usize + 1);
        while (v.len() as i64) < n {
            let u1: f64 = self.rng.gen::<f64>().max(1e-300);
            let u2: f64 = self.rng.gen();
            let r = (-2.0 * u1.ln()).sqrt();
            let (s, c) = (std::f64::consts::TAU * u2).sin_cos();
            v.push((r * c) as f32);
            v.push((r * s) as f32);
        }
        v.truncate(n as usize);
        Tensor::from_slice(&v).view(shape).to_device(device)
    }
}

/// The noise stream of room `index` of a request with `seed`: SplitMix64 of the seed,
/// offset by the index, mixed again. Rooms of one seed never share a stream, and
/// neither do rooms of nearby seeds (with `seed + index`, seeds 1 and 2 shared all
/// but one of their rooms).
pub fn room_seed(seed: u64, index: u64) -> u64 {
    splitmix64(splitmix64(seed).wrapping_add(index))
}

/// SplitMix64's output function (Steele, Lea & Flood 2014).
fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Noise for a batch whose row `i` is room `first + i` of the request and comes from
/// that room's own stream ([`room_seed`]), so a sample does not depend on the batch
/// it was drawn in.
struct RowNoise {
    rows: Vec<NoiseSource>,
    shape: Vec<i64>,
}

impl RowNoise {
    fn new(seed: u64, first: u64, shape: &[i64]) -> Self {
        let b = shape.first().copied().unwrap_or(1).max(0) as u64;
        Self {
            rows: (0..b).map(|i| NoiseSource::new(room_seed(seed, first.wrapping_add(i)))).collect(),
            shape: shape.to_vec(),
        }
    }

    fn randn(&mut self, device: Device) -> Tensor {
        let mut row_shape = self.shape.clone();
        row_shape[0] = 1;
        let parts: Vec<Tensor> = self.rows.iter_mut().map(|r| r.randn(&row_shape, device)).collect();
        Tensor::cat(&parts, 0)
    }
}

pub use hierrel_config::model::Prediction;

/// A discrete noise schedule over `T` steps, indexed 0..T (step 0 is the least noisy).
#[derive(Debug, Clone, PartialEq)]
pub struct NoiseSchedule {
    pub betas: Vec<f64>,
    pub alphas_cumprod: Vec<f64>,
}

impl NoiseSchedule {
    /// The schedule a model configuration names.
    pub fn of_model(cfg: &crate::model::ModelConfig) -> Self {
        let (steps, start, end) = cfg.schedule_params();
        Self::linear(steps, start, end)
    }

    /// Linear `β` from `beta_start` to `beta_end` over `steps` (DDPM: 1e-4 → 0.02, 1000).
    pub fn linear(steps: usize, beta_start: f64, beta_end: f64) -> Self {
        let steps = steps.max(1);
        let betas: Vec<f64> = (0..steps)
            .map(|i| {
                if steps == 1 {
                    beta_start
                } else {
                    beta_start + (beta_end - beta_start) * i as f64 / (steps - 1) as f64
                }
            })
            .collect();
        let mut acc = 1.0;
        let alphas_cumprod = betas
            .iter()
            .map(|b| {
                acc *= 1.0 - b;
                acc
            })
            .collect();
        Self { betas, alphas_cumprod }
    }

    /// The paper's schedule: linear 1e-4 → 0.02 over 1000 steps.
    pub fn ddpm() -> Self {
        Self::linear(1000, 1e-4, 0.02)
    }

    pub fn steps(&self) -> usize {
        self.betas.len()
    }

    /// `ᾱ_t`; `t = -1` (before the first step) gives 1.
    pub fn alpha_bar(&self, t: i64) -> f64 {
        if t < 0 {
            1.0
        } else {
            self.alphas_cumprod[(t as usize).min(self.steps() - 1)]
        }
    }

    /// `ᾱ_t` per batch element `[B]` (float32) for steps `t` ([B], int64).
    pub fn alpha_bar_at(&self, t: &Tensor, device: Device) -> Tensor {
        let table = Tensor::from_slice(&self.alphas_cumprod).to_device(device).to_kind(Kind::Float);
        table.index_select(0, t)
    }

    /// `ᾱ_t` shaped `[B, 1, 1]` to broadcast over `[B, slots, dim]`.
    fn gather(&self, t: &Tensor, device: Device) -> Tensor {
        self.alpha_bar_at(t, device).view([-1, 1, 1])
    }

    /// The forward process `x_t = √ᾱ_t·x0 + √(1−ᾱ_t)·ε` for per-element steps `t` ([B], int64).
    pub fn add_noise(&self, x0: &Tensor, noise: &Tensor, t: &Tensor) -> Tensor {
        let ab = self.gather(t, x0.device());
        x0 * ab.sqrt() + noise * ab.neg().g_add_scalar(1.0).sqrt()
    }

    /// The training target for `prediction`.
    pub fn target(&self, x0: &Tensor, noise: &Tensor, t: &Tensor, prediction: Prediction) -> Tensor {
        match prediction {
            Prediction::Epsilon => noise.shallow_clone(),
            Prediction::X0 => x0.shallow_clone(),
            Prediction::V => {
                let ab = self.gather(t, x0.device());
                noise * ab.sqrt() - x0 * ab.neg().g_add_scalar(1.0).sqrt()
            }
        }
    }

    /// The denoised layout `x̄0` from `x_t` and the network output (the paper's Eq. for
    /// x̄0 under ε-prediction; the v analogue otherwise).
    pub fn x0_from(&self, x_t: &Tensor, out: &Tensor, t: &Tensor, prediction: Prediction) -> Tensor {
        let ab = self.gather(t, x_t.device());
        match prediction {
            Prediction::Epsilon => (x_t - out * ab.neg().g_add_scalar(1.0).sqrt()) / ab.sqrt(),
            Prediction::V => x_t * ab.sqrt() - out * ab.neg().g_add_scalar(1.0).sqrt(),
            Prediction::X0 => out.shallow_clone(),
        }
    }

    /// ε from `x_t` and the network output.
    pub fn eps_from(&self, x_t: &Tensor, out: &Tensor, t: &Tensor, prediction: Prediction) -> Tensor {
        match prediction {
            Prediction::Epsilon => out.shallow_clone(),
            Prediction::V => {
                let ab = self.gather(t, x_t.device());
                out * ab.sqrt() + x_t * ab.neg().g_add_scalar(1.0).sqrt()
            }
            Prediction::X0 => {
                let ab = self.gather(t, x_t.device());
                (x_t - out * ab.sqrt()) / ab.neg().g_add_scalar(1.0).sqrt()
            }
        }
    }
}

/// A reverse-process sampler.
pub trait Sampler {
    /// The steps visited, from the noisiest down to 0.
    fn timesteps(&self, schedule: &NoiseSchedule) -> Vec<usize>;
    /// One step from `x_t` at `t` to the next step `t_prev` (−1 after the last).
    fn step(&self, schedule: &NoiseSchedule, s: &Step<'_>) -> Tensor;
}

/// The state one sampler step works on.
pub struct Step<'a> {
    pub t: usize,
    /// The next step, −1 after the last.
    pub t_prev: i64,
    pub x_t: &'a Tensor,
    /// The predicted `x̄0`.
    pub x0: &'a Tensor,
    /// The predicted `ε`.
    pub eps: &'a Tensor,
    /// Fresh standard Gaussian noise.
    pub noise: &'a Tensor,
}

/// Ancestral DDPM sampling over every step, posterior variance `β̃_t`.
#[derive(Debug, Clone, Copy, Default)]
pub struct Ddpm;

impl Sampler for Ddpm {
    fn timesteps(&self, schedule: &NoiseSchedule) -> Vec<usize> {
        (0..schedule.steps()).rev().collect()
    }

    fn step(&self, s: &NoiseSchedule, st: &Step<'_>) -> Tensor {
        let (t, x_t, x0, noise) = (st.t, st.x_t, st.x0, st.noise);
        let (ab, ab_prev) = (s.alpha_bar(t as i64), s.alpha_bar(t as i64 - 1));
        let beta = s.betas[t];
        let c0 = ab_prev.sqrt() * beta / (1.0 - ab);
        let ct = (1.0 - beta).sqrt() * (1.0 - ab_prev) / (1.0 - ab);
        let mean = x0 * c0 + x_t * ct;
        if t == 0 {
            mean
        } else {
            let var = beta * (1.0 - ab_prev) / (1.0 - ab);
            mean + noise * var.sqrt()
        }
    }
}

/// DDIM over `steps` evenly spaced steps; `eta` = 0 is deterministic.
#[derive(Debug, Clone, Copy)]
pub struct Ddim {
    pub steps: usize,
    pub eta: f64,
}

impl Sampler for Ddim {
    fn timesteps(&self, schedule: &NoiseSchedule) -> Vec<usize> {
        let n = schedule.steps();
        let k = self.steps.clamp(1, n);
        let mut ts: Vec<usize> =
            (0..k).map(|i| ((i as f64 + 0.5) * n as f64 / k as f64) as usize).map(|t| t.min(n - 1)).collect();
        ts.dedup();
        ts.reverse();
        ts
    }

    fn step(&self, s: &NoiseSchedule, st: &Step<'_>) -> Tensor {
        let (t, t_prev, x0, eps, noise) = (st.t, st.t_prev, st.x0, st.eps, st.noise);
        let (ab, ab_prev) = (s.alpha_bar(t as i64), s.alpha_bar(t_prev));
        let sigma = self.eta * ((1.0 - ab_prev) / (1.0 - ab) * (1.0 - ab / ab_prev)).max(0.0).sqrt();
        let dir = ((1.0 - ab_prev - sigma * sigma).max(0.0)).sqrt();
        let out = x0 * ab_prev.sqrt() + eps * dir;
        if sigma > 0.0 && t_prev >= 0 {
            out + noise * sigma
        } else {
            out
        }
    }
}

/// Known values for inpainting: `values` where `mask` is 1 (same shape as the sample).
pub struct Known<'a> {
    pub values: &'a Tensor,
    pub mask: &'a Tensor,
}

/// What to sample: the tensor shape `[B, slots, dim]`, where, from which seed, what
/// the network predicts, the clamp of `x̄0`, and optional known values.
pub struct SampleSpec<'a> {
    pub shape: Vec<i64>,
    pub device: Device,
    /// The request's seed; row `i` is room `first_room + i` of it ([`room_seed`]).
    pub seed: u64,
    pub first_room: u64,
    pub prediction: Prediction,
    /// `x̄0` is clamped to `±x0_clip` at every step (DiffuScene: 1, the data's range;
    /// [`crate::model::LayoutModel::encoding`] says a model's).
    pub x0_clip: f64,
    pub known: Option<Known<'a>>,
}

/// Runs the reverse process from Gaussian noise of `spec.shape` with `denoise(x_t, t)`
/// returning the network output for a `[B]` int64 step tensor. With `known`, the
/// known entries are replaced at every step by the known values noised to the
/// current level (replacement inpainting) and set exactly at the end. Deterministic:
/// row `i` of the batch draws its noise from room `first_room + i`'s stream ([`room_seed`]).
pub fn sample(
    schedule: &NoiseSchedule,
    sampler: &dyn Sampler,
    spec: &SampleSpec<'_>,
    mut denoise: impl FnMut(&Tensor, &Tensor) -> Tensor,
    progress: impl FnMut(usize, usize),
) -> Tensor {
    sample_guided(schedule, sampler, spec, |x, t, _| denoise(x, t), |_| None, progress)
}

/// What a guidance hook sees at one step of [`sample_guided`].
pub struct GuideStep<'a> {
    /// Index of the step (0 for the noisiest) and the number of steps.
    pub index: usize,
    pub steps: usize,
    pub t: usize,
    pub t_prev: i64,
    /// The denoised layout `x̄0` predicted at this step (clamped), with the known
    /// values (inpainting) in place.
    pub x0: &'a Tensor,
}

/// [`sample`] with the previous step's `x̄0` and a guidance hook. `denoise(x_t, t,
/// x0_prev)` also sees the clamped `x̄0` predicted at the previous step, known values
/// in place (`None` at the first), which a floor model reads the floor under. `guide` may return a move `Δ` of the layout (in
/// `x0` units, the sample's shape); the step's result `x_{t−1}` is then moved by
/// `√ᾱ_{t−1}·Δ`, i.e. its layout part by `Δ` (for DDIM exactly the sample it would
/// have drawn from `x̄0 + Δ`). A hook that returns `None` leaves the step bit for bit
/// as [`sample`]'s.
pub fn sample_guided(
    schedule: &NoiseSchedule,
    sampler: &dyn Sampler,
    spec: &SampleSpec<'_>,
    mut denoise: impl FnMut(&Tensor, &Tensor, Option<&Tensor>) -> Tensor,
    mut guide: impl FnMut(&GuideStep<'_>) -> Option<Tensor>,
    mut progress: impl FnMut(usize, usize),
) -> Tensor {
    let (shape, device) = (spec.shape.as_slice(), spec.device);
    let mut rng = RowNoise::new(spec.seed, spec.first_room, shape);
    let mut x = rng.randn(device);
    let ts = sampler.timesteps(schedule);
    let b = shape[0];
    let mut x0_prev: Option<Tensor> = None;
    for (k, &t) in ts.iter().enumerate() {
        let t_prev = ts.get(k + 1).map(|p| *p as i64).unwrap_or(-1);
        let tt = Tensor::full([b], t as i64, (Kind::Int64, device));
        if let Some(kn) = &spec.known {
            let n = rng.randn(device);
            let noised = schedule.add_noise(kn.values, &n, &tt);
            x = &x * (1.0 - kn.mask) + noised * kn.mask;
        }
        let out = tch::no_grad(|| denoise(&x, &tt, x0_prev.as_ref()));
        let x0 = schedule.x0_from(&x, &out, &tt, spec.prediction).clamp(-spec.x0_clip, spec.x0_clip);
        let eps = schedule.eps_from(&x, &out, &tt, spec.prediction);
        let noise = rng.randn(device);
        x = sampler.step(schedule, &Step { t, t_prev, x_t: &x, x0: &x0, eps: &eps, noise: &noise });
        // What the hooks see: the estimate with the known values in place (a kept
        // object is where it was given, not where the network guesses it).
        let seen = match &spec.known {
            Some(kn) => &x0 * (1.0 - kn.mask) + kn.values * kn.mask,
            None => x0,
        };
        if let Some(delta) = guide(&GuideStep { index: k, steps: ts.len(), t, t_prev, x0: &seen }) {
            x = &x + delta.to_kind(x.kind()) * schedule.alpha_bar(t_prev).sqrt();
        }
        progress(k + 1, ts.len());
        x0_prev = Some(seen);
    }
    if let Some(kn) = &spec.known {
        x = &x * (1.0 - kn.mask) + kn.values * kn.mask;
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ddpm_schedule_values() {
        let s = NoiseSchedule::ddpm();
        assert_eq!(s.steps(), 1000);
        assert!((s.alpha_bar(0) - (1.0 - 1e-4)).abs() < 1e-12);
        // Known value of the DDPM linear schedule: ᾱ_T ≈ 4.04e-5.
        assert!((s.alpha_bar(999) - 4.04e-5).abs() < 2e-6, "{}", s.alpha_bar(999));
        assert!(s.alphas_cumprod.windows(2).all(|w| w[1] < w[0]));
    }

    #[test]
    fn x0_recovery_is_exact_for_both_predictions() {
        let s = NoiseSchedule::ddpm();
        tch::manual_seed(0);
        let x0 = Tensor::randn([4, 5, 7], (Kind::Float, Device::Cpu)).clamp(-1.0, 1.0);
        let eps = Tensor::randn([4, 5, 7], (Kind::Float, Device::Cpu));
        let t = Tensor::from_slice(&[0i64, 10, 500, 999]);
        let xt = s.add_noise(&x0, &eps, &t);
        for p in [Prediction::Epsilon, Prediction::V, Prediction::X0] {
            let target = s.target(&x0, &eps, &t, p);
            let back = s.x0_from(&xt, &target, &t, p);
            let err = (back - &x0).abs().max().double_value(&[]);
            // Float32 and 1/√ᾱ ≈ 157 at t = 999 for ε.
            assert!(err < 2e-3, "{p:?} {err}");
            let e = s.eps_from(&xt, &target, &t, p);
            assert!((e - &eps).abs().max().double_value(&[]) < 1e-3);
        }
    }

    /// An oracle denoiser that knows x0: both samplers must land on x0.
    #[test]
    fn samplers_reach_the_oracle_target() {
        let s = NoiseSchedule::ddpm();
        tch::manual_seed(1);
        let x0 = Tensor::rand([2, 3, 4], (Kind::Float, Device::Cpu)) * 2.0 - 1.0;
        for (name, sampler) in [("ddpm", &Ddpm as &dyn Sampler), ("ddim50", &Ddim { steps: 50, eta: 0.0 })] {
            let mut calls = 0;
            let spec = SampleSpec {
                shape: vec![2, 3, 4],
                device: Device::Cpu,
                seed: 7,
                first_room: 0,
                prediction: Prediction::Epsilon,
                x0_clip: 1.0,
                known: None,
            };
            let out = sample(
                &s,
                sampler,
                &spec,
                |xt, t| {
                    calls += 1;
                    let ab = s.gather(t, Device::Cpu);
                    (xt - &x0 * ab.sqrt()) / ab.neg().g_add_scalar(1.0).sqrt()
                },
                |_, _| {},
            );
            assert_eq!(calls, if name == "ddpm" { 1000 } else { 50 });
            let err = (out - &x0).abs().max().double_value(&[]);
            assert!(err < 2e-3, "{name}: {err}");
        }
    }

    #[test]
    fn inpainting_keeps_known_values_and_seed_is_deterministic() {
        let s = NoiseSchedule::linear(50, 1e-4, 0.2);
        let known = Tensor::full([1, 4, 3], 0.5, (Kind::Float, Device::Cpu));
        let mask = Tensor::from_slice(&[1f32, 1., 1., 0., 0., 0., 1., 0., 1., 0., 0., 0.]).view([1, 4, 3]);
        let run = |seed| {
            let spec = SampleSpec {
                shape: vec![1, 4, 3],
                device: Device::Cpu,
                seed,
                first_room: 0,
                prediction: Prediction::Epsilon,
                x0_clip: 1.0,
                known: Some(Known { values: &known, mask: &mask }),
            };
            sample(&s, &Ddpm, &spec, |xt, _| xt * 0.1, |_, _| {})
        };
        let a = run(3);
        let kept = (&a - &known) * &mask;
        assert_eq!(kept.abs().max().double_value(&[]), 0.0);
        assert!(a.equal(&run(3)));
        assert!(!a.equal(&run(4)));
        let ts = Ddim { steps: 10, eta: 0.0 }.timesteps(&s);
        assert_eq!(ts.len(), 10);
        assert!(ts.windows(2).all(|w| w[0] > w[1]));
    }

    /// Consecutive seeds used to share all but one of their rooms (room `i` of seed `s`
    /// was stream `s + i`): 8 seeds × 1000 rooms now never repeat a stream.
    #[test]
    fn rooms_of_nearby_seeds_never_share_a_stream() {
        let mut seen = std::collections::HashSet::new();
        for seed in 0..8u64 {
            for i in 0..1000u64 {
                assert!(seen.insert(room_seed(seed, i)), "seed {seed} room {i} repeats a stream");
            }
        }
        assert_eq!(room_seed(3, 5), room_seed(3, 5));
    }
}
