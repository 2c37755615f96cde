//! The denoising loop (the generation pipeline's core, as in HF diffusers: apart from
//! the schedules and samplers of [`crate::diffusion`] and from any network):
//! [`sample`] runs the reverse process for a denoiser, with replacement inpainting of
//! known values (scene completion, rearrangement) and the `x̄0` clip range as a
//! setting ([`SampleSpec::x0_clip`], diffusers' `clip_sample_range`);
//! [`sample_guided`] adds the physical guidance of [`crate::guidance`] on the last
//! steps.

use crate::diffusion::*;
use tch::{Device, Kind, Tensor};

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

/// Known values for inpainting: `values` where `mask` is 1 (same shape as the sample).
pub struct Known<'a> {
    /// Clean (un-noised) layout values `[B, slots, dim]`, read where `mask` is 1.
    pub values: &'a Tensor,
    /// `[B, slots, dim]` floats, 1 for a known entry and 0 for one to generate.
    pub mask: &'a Tensor,
}

/// What to sample: the tensor shape `[B, slots, dim]`, where, from which seed, what
/// the network predicts, the clamp of `x̄0`, and optional known values.
pub struct SampleSpec<'a> {
    /// Shape of the sample, `[B, slots, dim]` (must have a batch axis first).
    pub shape: Vec<i64>,
    /// Device the sample and its noise live on.
    pub device: Device,
    /// The request's seed; row `i` is room `first_room + i` of it ([`room_seed`]).
    pub seed: u64,
    /// Index in the request of the batch's first room.
    pub first_room: u64,
    /// What the denoiser's output is (ε, v or `x0`).
    pub prediction: Prediction,
    /// `x̄0` is clamped to `±x0_clip` at every step (DiffuScene: 1, the data's range;
    /// [`crate::model::LayoutModel::encoding`] says a model's).
    pub x0_clip: f64,
    /// Values to inpaint; `None` generates every entry.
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
    /// Index of the step among those visited (0 for the noisiest).
    pub index: usize,
    /// Number of steps the sampler visits.
    pub steps: usize,
    /// The schedule step `t` of this step, in `0..T`.
    pub t: usize,
    /// The schedule step the sampler moves to, −1 after the last.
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
}
