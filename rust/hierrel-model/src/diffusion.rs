//! Noise schedules and samplers, kept apart from any network (as in HF diffusers).
//!
//! [`NoiseSchedule`] holds `β_t` and `ᾱ_t = Π(1 − β_i)` and does the forward process
//! and the `x̄0` recovery for every prediction target (ε, v, x0 and EDM's
//! preconditioning, whose per-channel data scale it keeps). [`Sampler`]s turn a denoiser into
//! samples: ancestral [`Ddpm`] over all steps (the paper's) and [`Ddim`] over a
//! chosen number of steps. The reverse process itself, for any denoiser, is
//! [`crate::pipeline`].

use rand::{Rng, SeedableRng};
use tch::{Device, Kind, Tensor};

/// Gaussian noise from a seeded ChaCha8 stream, independent of libtorch's global
/// generator (so sampling is deterministic by seed across threads and devices).
pub struct NoiseSource {
    rng: rand_chacha::ChaCha8Rng,
}

impl NoiseSource {
    /// A stream seeded with `seed` (the same seed always gives the same samples).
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

pub use hierrel_config::model::Prediction;

/// A discrete noise schedule over `T` steps, indexed 0..T (step 0 is the least noisy).
#[derive(Debug, Clone, PartialEq)]
pub struct NoiseSchedule {
    /// `β_t` per step `t` in `0..T` (the paper's: linear from 1e-4 to 0.02).
    pub betas: Vec<f64>,
    /// `ᾱ_t = Π_{i ≤ t}(1 − β_i)` per step, parallel to `betas`.
    pub alphas_cumprod: Vec<f64>,
    /// The data scale `σ_d` per slot channel of EDM's preconditioning
    /// ([`Prediction::Edm`]; empty otherwise, and read as 1 — v's parameterisation —
    /// where an `edm` model has none).
    pub sigma_data: Vec<f64>,
    /// The data mean `μ` per slot channel EDM's preconditioning is centred on (empty
    /// reads as 0).
    pub data_mean: Vec<f64>,
}

impl NoiseSchedule {
    /// The schedule a model configuration names.
    pub fn of_model(cfg: &crate::model::ModelConfig) -> Self {
        let (steps, start, end) = cfg.schedule_params();
        Self { sigma_data: cfg.sigma_data.clone(), data_mean: cfg.data_mean.clone(), ..Self::linear(steps, start, end) }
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
        Self { betas, alphas_cumprod, sigma_data: Vec::new(), data_mean: Vec::new() }
    }

    /// The paper's schedule: linear 1e-4 → 0.02 over 1000 steps.
    pub fn ddpm() -> Self {
        Self::linear(1000, 1e-4, 0.02)
    }

    /// The number of steps `T`.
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
        self.gather_table(&self.alphas_cumprod, &t.to_device(device))
    }

    /// `ᾱ_t` shaped `[B, 1, 1]` to broadcast over `[B, slots, dim]`.
    pub(crate) fn gather(&self, t: &Tensor, device: Device) -> Tensor {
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
            Prediction::Edm => {
                // F = (y0 − c_skip·y_t) / c_out about the mean: y0 = x0 − μ, y_t = x_t − √ᾱ·μ.
                let (skip, out) = self.edm_coefficients(t, x0.device());
                let mu = self.data_mean_tensor(x0.device());
                let y0 = x0 - &mu;
                (&y0 - self.add_noise(&y0, noise, t) * skip) / out
            }
        }
    }

    /// EDM's `(c_skip, c_out)` on the VP input `x_t` at steps `t`, shaped `[B, 1, C]`
    /// over the channels of [`Self::sigma_data`] (`[B, 1, 1]` at `σ_d = 1` when it is
    /// empty): `x̄0 = c_skip·x_t + c_out·F`.
    /// A channel of scale 0 is x0's: `c_skip = 0`, `c_out = 1`.
    fn edm_coefficients(&self, t: &Tensor, device: Device) -> (Tensor, Tensor) {
        let ab = self.gather(t, device);
        let sd = self.sigma_data_tensor(device);
        let var = sd.square();
        // D = 1 − ᾱ + ᾱ·σ_d², the variance of x_t per channel.
        let d = ab.neg().g_add_scalar(1.0) + &ab * &var;
        let skip = &var * ab.sqrt() / &d;
        let out = &sd * ab.neg().g_add_scalar(1.0).sqrt() / d.sqrt();
        let as_x0 = sd.eq(0.0);
        (skip, out.masked_fill(&as_x0, 1.0))
    }

    /// [`Self::data_mean`] as `[1, 1, C]` float32 (`[1, 1, 1]` of 0 when empty).
    fn data_mean_tensor(&self, device: Device) -> Tensor {
        let mu = if self.data_mean.is_empty() { vec![0.0] } else { self.data_mean.clone() };
        Tensor::from_slice(&mu).to_kind(Kind::Float).to_device(device).view([1, 1, -1])
    }

    /// [`Self::sigma_data`] as `[1, 1, C]` float32 (`[1, 1, 1]` of 1 when empty).
    fn sigma_data_tensor(&self, device: Device) -> Tensor {
        let sd = if self.sigma_data.is_empty() { vec![1.0] } else { self.sigma_data.clone() };
        Tensor::from_slice(&sd).to_kind(Kind::Float).to_device(device).view([1, 1, -1])
    }

    /// Loss weights per batch element, shaped `[B, 1, 1]`, on the squared error of
    /// `prediction`'s target, that weight the loss — written as an error on x̄0 — by
    /// `SNR_t = ᾱ_t / (1 − ᾱ_t)` clipped to `[lo, hi]`: `[0, 5]` is Min-SNR-5 (Hang et
    /// al., ICCV 2023), `[1, 1]` x0-prediction's own loss (every step alike), `[0, ∞)`
    /// ε-prediction's (the nearly clean steps dominate). Normalised to a mean of 1 over
    /// the schedule's steps, so the diffusion loss keeps its scale against the other
    /// terms.
    /// Under EDM the weights are per channel (`[B, 1, C]`: its own weight on the `x̄0`
    /// error, `1/c_out² = SNR_t + 1/σ_d²`, depends on the channel's scale) and
    /// normalised as x0's: its weighted loss is x0's with the same clip on the same
    /// `x̄0` error, so the two differ only in how the network's output becomes `x̄0`.
    pub fn snr_clip_weights(&self, t: &Tensor, prediction: Prediction, clip: [f64; 2]) -> Tensor {
        match prediction {
            Prediction::Edm => {
                // The F error is the x̄0 error over c_out: weighting it by c_out² makes it x0's.
                let x0_weights = self.gather_table(&self.snr_clip_table(Prediction::X0, clip), t).view([-1, 1, 1]);
                let (_, c_out) = self.edm_coefficients(t, t.device());
                x0_weights * c_out.square()
            }
            _ => self.gather_table(&self.snr_clip_table(prediction, clip), t).view([-1, 1, 1]),
        }
    }

    /// The weight `λ(t)` per batch element (`[B]`) that the diffusion loss of
    /// `prediction`, reweighted by `snr_clip` if given ([`Self::snr_clip_weights`]),
    /// puts on the squared `x̄0` error, divided by ε-prediction's `SNR_t`: 1 for plain
    /// ε; the factor that keeps a term's per-step balance against the diffusion loss
    /// what it is under ε (`losses.epsilon_balance`). EDM with a clip is x0 with it
    /// ([`Self::snr_clip_weights`]); without one its weight differs per channel and this
    /// takes their mean (the configuration refuses the balance there).
    pub fn epsilon_balance(&self, t: &Tensor, prediction: Prediction, snr_clip: Option<[f64; 2]>) -> Tensor {
        if let (Prediction::Edm, Some(c)) = (prediction, snr_clip) {
            return self.epsilon_balance(t, Prediction::X0, Some(c));
        }
        let clip = snr_clip.map(|c| self.snr_clip_table(prediction, c));
        let table: Vec<f64> = self
            .alphas_cumprod
            .iter()
            .enumerate()
            .map(|(i, &ab)| {
                let snr = snr(ab);
                let own = self.own_x0_weight(prediction, snr) / snr.max(1e-12);
                clip.as_ref().map_or(own, |c| own * c[i])
            })
            .collect();
        self.gather_table(&table, t)
    }

    /// [`Self::snr_clip_weights`] per schedule step, as one table.
    fn snr_clip_table(&self, prediction: Prediction, [lo, hi]: [f64; 2]) -> Vec<f64> {
        let table: Vec<f64> = self
            .alphas_cumprod
            .iter()
            .map(|&ab| {
                let snr = snr(ab);
                snr.clamp(lo, hi) / self.own_x0_weight(prediction, snr)
            })
            .collect();
        let mean = table.iter().sum::<f64>() / table.len() as f64;
        table.iter().map(|w| w / mean).collect()
    }

    /// A per-step table's values at the steps `t` ([B], int64), float32 `[B]`.
    fn gather_table(&self, table: &[f64], t: &Tensor) -> Tensor {
        Tensor::from_slice(table).to_device(t.device()).to_kind(Kind::Float).index_select(0, t)
    }

    /// The denoised layout `x̄0` from `x_t` and the network output (the paper's Eq. for
    /// x̄0 under ε-prediction; the v analogue otherwise).
    pub fn x0_from(&self, x_t: &Tensor, out: &Tensor, t: &Tensor, prediction: Prediction) -> Tensor {
        let ab = self.gather(t, x_t.device());
        match prediction {
            Prediction::Epsilon => (x_t - out * ab.neg().g_add_scalar(1.0).sqrt()) / ab.sqrt(),
            Prediction::V => x_t * ab.sqrt() - out * ab.neg().g_add_scalar(1.0).sqrt(),
            Prediction::X0 => out.shallow_clone(),
            Prediction::Edm => {
                let (skip, c_out) = self.edm_coefficients(t, x_t.device());
                let mu = self.data_mean_tensor(x_t.device());
                let ab = self.gather(t, x_t.device());
                (x_t - &mu * ab.sqrt()) * skip + out * c_out + mu
            }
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
            Prediction::X0 | Prediction::Edm => {
                let ab = self.gather(t, x_t.device());
                let x0 = self.x0_from(x_t, out, t, prediction);
                (x_t - x0 * ab.sqrt()) / ab.neg().g_add_scalar(1.0).sqrt()
            }
        }
    }

    /// The weight that the plain squared error on `prediction`'s target puts on the
    /// squared `x̄0` error at signal-to-noise ratio `snr` (`‖ε̂ − ε‖² = SNR·‖x̂0 − x0‖²`,
    /// `‖v̂ − v‖² = (SNR + 1)·‖x̂0 − x0‖²`; EDM's `SNR + 1/σ_d²`, 1 on a channel it
    /// predicts as x0, here averaged over the channels), kept away from 0.
    fn own_x0_weight(&self, prediction: Prediction, snr: f64) -> f64 {
        match prediction {
            Prediction::Epsilon => snr.max(1e-12),
            Prediction::V => snr + 1.0,
            Prediction::X0 => 1.0,
            Prediction::Edm => {
                if self.sigma_data.is_empty() {
                    return snr + 1.0;
                }
                let own = |s: f64| if s == 0.0 { 1.0 } else { snr + 1.0 / (s * s) };
                self.sigma_data.iter().map(|&s| own(s)).sum::<f64>() / self.sigma_data.len() as f64
            }
        }
    }
}

/// `SNR_t = ᾱ_t / (1 − ᾱ_t)`, finite at `ᾱ_t = 1`.
fn snr(alpha_bar: f64) -> f64 {
    alpha_bar / (1.0 - alpha_bar).max(1e-12)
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
    /// The current step, in `0..T`.
    pub t: usize,
    /// The next step, −1 after the last.
    pub t_prev: i64,
    /// The noisy layout at step `t`, `[B, slots, dim]`.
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
    /// Steps visited, clamped to `1..=T` (fewer if two round to the same step).
    pub steps: usize,
    /// Stochasticity: 0 deterministic, 1 the DDPM posterior variance.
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

    /// A DDPM schedule with EDM data scales for 7 channels (small, as positions are,
    /// to 1), channel 5 predicted as x0 (scale 0).
    fn edm_schedule() -> NoiseSchedule {
        NoiseSchedule {
            sigma_data: vec![0.1, 0.3, 0.5, 0.8, 1.0, 0.0, 0.05],
            data_mean: vec![0.0, 0.2, -0.3, 0.0, -0.9, 0.0, 0.5],
            ..NoiseSchedule::ddpm()
        }
    }

    #[test]
    fn x0_recovery_is_exact_for_every_prediction() {
        let s = edm_schedule();
        tch::manual_seed(0);
        let x0 = Tensor::randn([4, 5, 7], (Kind::Float, Device::Cpu)).clamp(-1.0, 1.0);
        let eps = Tensor::randn([4, 5, 7], (Kind::Float, Device::Cpu));
        let t = Tensor::from_slice(&[0i64, 10, 500, 999]);
        let xt = s.add_noise(&x0, &eps, &t);
        for p in [Prediction::Epsilon, Prediction::V, Prediction::X0, Prediction::Edm] {
            let target = s.target(&x0, &eps, &t, p);
            let back = s.x0_from(&xt, &target, &t, p);
            let err = (back - &x0).abs().max().double_value(&[]);
            // Float32 and 1/√ᾱ ≈ 157 at t = 999 for ε.
            assert!(err < 2e-3, "{p:?} {err}");
            let e = s.eps_from(&xt, &target, &t, p);
            assert!((e - &eps).abs().max().double_value(&[]) < 1e-3);
        }
    }

    /// EDM's preconditioning: at `σ_d = 1` it is v's parameterisation (`F = −v`); the
    /// input passes through at the clean end (`c_skip → 1`, `c_out → 0`) and the output
    /// is the layout at the noisy end (`c_skip → 0`, `c_out → σ_d`); its target has unit
    /// variance per channel where the data has scale `σ_d` (EDM's aim).
    #[test]
    fn edm_preconditioning_is_vs_at_unit_scale_and_passes_the_input_through_when_clean() {
        let t = Tensor::from_slice(&[0i64, 300, 999]);
        let unit = NoiseSchedule { sigma_data: vec![1.0; 7], ..NoiseSchedule::ddpm() };
        tch::manual_seed(3);
        let (xt, out) = (
            Tensor::randn([3, 5, 7], (Kind::Float, Device::Cpu)),
            Tensor::randn([3, 5, 7], (Kind::Float, Device::Cpu)),
        );
        let edm = unit.x0_from(&xt, &out, &t, Prediction::Edm);
        let v = unit.x0_from(&xt, &out.neg(), &t, Prediction::V);
        assert!((edm - v).abs().max().double_value(&[]) < 1e-5);
        let s = edm_schedule();
        let (skip, c_out) = s.edm_coefficients(&t, Device::Cpu);
        assert_eq!(skip.size(), [3, 1, 7]);
        for c in 0..7i64 {
            let sd = s.sigma_data[c as usize];
            if sd == 0.0 {
                // Predicted as x0: the output is the layout at every step.
                for i in 0..3 {
                    assert_eq!((skip.double_value(&[i, 0, c]), c_out.double_value(&[i, 0, c])), (0.0, 1.0));
                }
                continue;
            }
            // t = 0: √(1 − ᾱ) = 0.01, so the skip is within σ_d⁻²·1e-4 of 1.
            assert!((skip.double_value(&[0, 0, c]) - 1.0).abs() < 1e-4 / (sd * sd) + 1e-6, "{c}");
            assert!(c_out.double_value(&[0, 0, c]) < 0.011, "{c}");
            // t = 999: √ᾱ ≈ 0.0064 and D ≈ 1, so the skip is about σ_d²·0.0064.
            assert!(skip.double_value(&[2, 0, c]) < 0.007 * sd * sd + 1e-6, "{c}");
            assert!((c_out.double_value(&[2, 0, c]) - sd).abs() < 1e-3, "{c}");
        }
        // At the noisy end an output of 0 answers the data mean.
        let zero = s.x0_from(&xt, &out.zeros_like(), &t, Prediction::Edm).select(0, 2);
        let mu = Tensor::from_slice(&s.data_mean).to_kind(Kind::Float).view([1, 7]);
        assert!((zero - mu).abs().max().double_value(&[]) < 0.03);
        // Data of mean μ and scale σ_d per channel: the target's variance is 1 in every
        // channel, at every step.
        tch::manual_seed(4);
        let sd = Tensor::from_slice(&s.sigma_data).to_kind(Kind::Float).view([1, 1, 7]);
        let mu = Tensor::from_slice(&s.data_mean).to_kind(Kind::Float).view([1, 1, 7]);
        let x0 = Tensor::randn([3000, 1, 7], (Kind::Float, Device::Cpu)) * &sd + mu;
        let eps = Tensor::randn([3000, 1, 7], (Kind::Float, Device::Cpu));
        for step in [10i64, 200, 600, 990] {
            let tt = Tensor::full([3000], step, (Kind::Int64, Device::Cpu));
            let var = s.target(&x0, &eps, &tt, Prediction::Edm).square().mean_dim(&[0i64, 1][..], false, Kind::Float);
            for c in (0..7i64).filter(|&c| s.sigma_data[c as usize] > 0.0) {
                assert!(
                    (var.double_value(&[c]) - 1.0).abs() < 0.1,
                    "step {step} channel {c}: {}",
                    var.double_value(&[c])
                );
            }
        }
    }

    /// A layout batch noised at `steps`, with an arbitrary network output.
    struct Case {
        s: NoiseSchedule,
        x0: Tensor,
        eps: Tensor,
        out: Tensor,
        t: Tensor,
        xt: Tensor,
    }

    impl Case {
        fn new(seed: i64, steps: &[i64]) -> Self {
            let s = edm_schedule();
            tch::manual_seed(seed);
            let shape = [steps.len() as i64, 5, 7];
            let x0 = Tensor::randn(shape, (Kind::Float, Device::Cpu)).clamp(-1.0, 1.0);
            let eps = Tensor::randn(shape, (Kind::Float, Device::Cpu));
            let out = Tensor::randn(shape, (Kind::Float, Device::Cpu));
            let t = Tensor::from_slice(steps);
            let xt = s.add_noise(&x0, &eps, &t);
            Self { s, x0, eps, out, t, xt }
        }
    }

    /// For any network output and every target, the weighted error on the target is
    /// `SNR_t` clipped to `[lo, hi]` times the error on x̄0, up to one constant per
    /// target; the weights average 1 over the schedule; `[0, ∞)` leaves ε's loss and
    /// `[1, 1]` x0's as they were.
    #[test]
    fn snr_clip_weights_weight_the_x0_error_by_the_clipped_snr() {
        let steps = [5i64, 60, 200, 400, 700, 990];
        let Case { s, x0, eps, out, t, xt } = Case::new(1, &steps);
        for (p, [lo, hi]) in [
            (Prediction::Epsilon, [0.0, 5.0]),
            (Prediction::V, [0.0, 5.0]),
            (Prediction::X0, [0.0, 5.0]),
            (Prediction::X0, [1.0, 5.0]),
            (Prediction::Epsilon, [0.5, 20.0]),
        ] {
            let w = s.snr_clip_weights(&t, p, [lo, hi]).view([-1]);
            let on_target = (&out - s.target(&x0, &eps, &t, p)).square().mean_dim(&[1i64, 2][..], false, Kind::Float);
            let on_x0 = (s.x0_from(&xt, &out, &t, p) - &x0).square().mean_dim(&[1i64, 2][..], false, Kind::Float);
            let ratios: Vec<f64> = steps
                .iter()
                .enumerate()
                .map(|(i, &ti)| {
                    let ab = s.alpha_bar(ti);
                    let clipped = (ab / (1.0 - ab)).clamp(lo, hi);
                    let i = i as i64;
                    w.double_value(&[i]) * on_target.double_value(&[i]) / (clipped * on_x0.double_value(&[i]))
                })
                .collect();
            for r in &ratios {
                assert!((r / ratios[0] - 1.0).abs() < 2e-3, "{p:?}: {ratios:?}");
            }
            let all = Tensor::arange(s.steps() as i64, (Kind::Int64, Device::Cpu));
            let mean = s.snr_clip_weights(&all, p, [lo, hi]).mean(Kind::Float).double_value(&[]);
            assert!((mean - 1.0).abs() < 1e-4, "{p:?} mean {mean}");
        }
        for (p, clip) in [(Prediction::Epsilon, [0.0, f64::INFINITY]), (Prediction::X0, [1.0, 1.0])] {
            let plain = s.snr_clip_weights(&t, p, clip);
            assert!((plain - 1.0).abs().max().double_value(&[]) < 1e-5, "{p:?}");
        }
        // EDM's weighted loss is x0's on the same x̄0, channel by channel: the two
        // differ only in how the network's output becomes x̄0.
        for clip in [[1.0, 5.0], [0.0, 5.0], [1.0, 1.0]] {
            let x0_hat = s.x0_from(&xt, &out, &t, Prediction::Edm);
            let on_f = (&out - s.target(&x0, &eps, &t, Prediction::Edm)).square()
                * s.snr_clip_weights(&t, Prediction::Edm, clip);
            let on_x0 = (&x0_hat - &x0).square() * s.snr_clip_weights(&t, Prediction::X0, clip);
            let rel = ((&on_f - &on_x0).abs().max() / on_x0.abs().max()).double_value(&[]);
            assert!(rel < 1e-3, "{clip:?}: {rel}");
        }
    }

    /// `epsilon_balance · SNR_t` is exactly the weight the configured diffusion loss
    /// puts on the `x̄0` error, for every target, with and without an SNR clip; under
    /// x0 it turns `ᾱ_t` into `1 − ᾱ_t`; under ε it is 1.
    #[test]
    fn epsilon_balance_is_the_diffusion_losss_x0_weight_over_the_snr() {
        let steps = [3i64, 90, 250, 520, 800];
        let Case { s, x0, eps, out, t, xt } = Case::new(2, &steps);
        let per_room = |a: Tensor| a.mean_dim(&[1i64, 2][..], false, Kind::Float);
        for p in [Prediction::Epsilon, Prediction::V, Prediction::X0, Prediction::Edm] {
            // EDM's own weight differs per channel: with no clip there is no one balance.
            let clips: &[Option<[f64; 2]>] = if p == Prediction::Edm {
                &[Some([0.0, 5.0]), Some([1.0, 5.0])]
            } else {
                &[None, Some([0.0, 5.0]), Some([1.0, 5.0])]
            };
            for &clip in clips {
                let sq = (&out - s.target(&x0, &eps, &t, p)).square();
                let on_target = per_room(match clip {
                    Some(c) => sq * s.snr_clip_weights(&t, p, c),
                    None => sq,
                });
                let on_x0 = per_room((s.x0_from(&xt, &out, &t, p) - &x0).square());
                let b = s.epsilon_balance(&t, p, clip);
                for (i, &ti) in steps.iter().enumerate() {
                    let ab = s.alpha_bar(ti);
                    let i = i as i64;
                    let lambda = b.double_value(&[i]) * ab / (1.0 - ab);
                    let r = on_target.double_value(&[i]) / (lambda * on_x0.double_value(&[i]));
                    assert!((r - 1.0).abs() < 2e-3, "{p:?} {clip:?} t {ti}: {r}");
                }
            }
        }
        let ab = s.alpha_bar_at(&t, Device::Cpu);
        let x0_weight = &ab * s.epsilon_balance(&t, Prediction::X0, None);
        let one_minus: Tensor = 1.0 - &ab;
        assert!((x0_weight - one_minus).abs().max().double_value(&[]) < 1e-5);
        let eps_weight = s.epsilon_balance(&t, Prediction::Epsilon, None);
        assert!((eps_weight - 1.0).abs().max().double_value(&[]) < 1e-6);
    }

    /// An oracle denoiser that knows x0: both samplers must land on x0.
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
