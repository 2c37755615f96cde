//! Training-step time of the `small` denoiser at batch 128 on CPU, with and without
//! each triplet loss (`HIERREL_IOU=exact|raster`, default exact, raster at
//! `HIERREL_RES`, default 128; `HIERREL_FORM=iou|mse|pairwise`, default iou), sampling
//! latency for one room and throughput for 1000 rooms with DDPM-1000 and DDIM-50, and
//! the parameter counts of both presets.
//! `cargo bench -p hierrel-model --bench train_step`.
#![allow(clippy::unwrap_used, clippy::expect_used)] // test and bench code: a failed step is the failure

use hierrel_data::dataset::{Bounds, SlotLayout};
use hierrel_data::future::shipped_extent_table;
use hierrel_data::synth::{synthesize_with, SynthConfig};
use hierrel_model::denoiser::{parameter_count, Denoiser, DenoiserConfig};
use hierrel_model::diffusion::{Ddim, NoiseSchedule, Prediction};
use hierrel_model::pipeline::{sample, SampleSpec};
use hierrel_model::relation_loss::{relation_losses, IouMethod, LossForm, RelationLossConfig, TripletBatch};
use hierrel_model::tensors::TensorDataset;
use hierrel_relations::{extract, RoomTriplets, TripletConfig};
use hierrel_scene::{RoomType, Scene};
use std::time::Instant;
use tch::nn::OptimizerConfig;
use tch::{nn, Device, Kind, Tensor};

/// A `[losses]` setting from the environment variable `var`, in the config's own
/// spelling (`iou = "exact"`, `form = "mse"`); a misspelt value stops the bench rather
/// than timing the default under another name.
fn setting<T: serde::de::DeserializeOwned>(var: &str, default: &str) -> T {
    let v = std::env::var(var).unwrap_or_else(|_| default.to_string());
    serde_json::from_value(serde_json::Value::String(v.clone()))
        .unwrap_or_else(|e| panic!("{var}={v}: not a value of its [losses] key ({e})"))
}

fn main() {
    let res: i64 = std::env::var("HIERREL_RES").ok().and_then(|v| v.parse().ok()).unwrap_or(128);
    let iou: IouMethod = setting("HIERREL_IOU", "exact");
    let form: LossForm = setting("HIERREL_FORM", "iou");
    let room = RoomType::Bedroom;
    let table = shipped_extent_table().expect("table");
    let set = synthesize_with(
        &SynthConfig { room, count: 512, seed: 0, test_fraction: 0.0 },
        &table,
        Some(hierrel_data::synth::procedural_variants()),
    )
    .expect("synth");
    let scenes: Vec<&Scene> = set.scenes.iter().collect();
    let bounds = Bounds::from_scenes(scenes.iter().copied(), false).expect("bounds");
    let lay = SlotLayout::new(room);
    let ds = TensorDataset::from_scenes(&scenes, lay, bounds.clone(), false).expect("encode");
    let rts: Vec<RoomTriplets> = set.scenes.iter().map(|s| extract(s, &TripletConfig::default())).collect();
    let vs = nn::VarStore::new(Device::Cpu);
    let net = Denoiser::new(&vs.root(), lay, &DenoiserConfig::small());
    let mut opt = nn::Adam::default().build(&vs, 2e-4).expect("adam");
    let sched = NoiseSchedule::ddpm();
    println!(
        "threads: {}, small preset: {} parameters, form {form:?}, IoU {iou:?} (raster {res}²)",
        tch::get_num_threads(),
        parameter_count(&vs)
    );
    println!("| losses | median step ms | ratio to diffusion only |\n|---|---:|---:|");
    let mut base = f64::NAN;
    for (name, w) in [
        ("diffusion only", [0.0, 0.0, 0.0]),
        ("+ O2R", [0.025, 0.0, 0.0]),
        ("+ O2O", [0.0, 0.05, 0.0]),
        ("+ C2C", [0.0, 0.0, 0.04]),
        ("+ all three", [0.025, 0.05, 0.04]),
    ] {
        let cfg = RelationLossConfig { o2r: w[0], o2o: w[1], c2c: w[2], res, iou, form, ..Default::default() };
        let mut times = Vec::new();
        for step in 0..12 {
            let idx: Vec<usize> = (0..128).map(|k| (step * 131 + k * 7) % ds.len()).collect();
            let t0 = Instant::now();
            let b = ds.batch(&idx, Device::Cpu);
            let t = Tensor::randint(1000, [128], (Kind::Int64, Device::Cpu));
            let eps = Tensor::randn_like(&b.x);
            let xt = sched.add_noise(&b.x, &eps, &t);
            let out = net.forward(&xt, &t, None);
            let mut loss = (&out - &eps).square().mean(Kind::Float);
            if w.iter().any(|v| *v > 0.0) {
                let refs: Vec<&RoomTriplets> = idx.iter().map(|&i| &rts[i]).collect();
                let tb = TripletBatch::new(&refs, &vec![0; refs.len()], lay.slots, Device::Cpu);
                let x0h = sched.x0_from(&xt, &out, &t, Prediction::Epsilon);
                let l = relation_losses(&tb, &b.x, &x0h, &bounds, &cfg, None);
                for (k, wk) in w.iter().enumerate() {
                    if *wk > 0.0 {
                        loss += &l[k] * *wk;
                    }
                }
            }
            opt.zero_grad();
            loss.backward();
            opt.clip_grad_norm(10.0);
            opt.step();
            if step >= 2 {
                times.push(t0.elapsed().as_secs_f64());
            }
        }
        times.sort_by(f64::total_cmp);
        let med = times[times.len() / 2] * 1e3;
        if name == "diffusion only" {
            base = med;
        }
        println!("| {name} | {med:.1} | {:.2} |", med / base);
    }
    let paper = {
        let vs = nn::VarStore::new(Device::Cpu);
        let _ = Denoiser::new(&vs.root(), SlotLayout::new(RoomType::LivingRoom), &DenoiserConfig::paper());
        parameter_count(&vs)
    };
    println!("parameters: small {} (bedroom layout), paper {} (living-room layout)", parameter_count(&vs), paper);
    println!("| sampler | rooms | batch | seconds | s per room |\n|---|---:|---:|---:|---:|");
    let quick = std::env::var("HIERREL_QUICK").is_ok();
    let cases: Vec<(&str, usize, i64)> = if quick {
        vec![("DDIM-50", 50, 1), ("DDIM-50", 50, 100)]
    } else {
        vec![("DDIM-50", 50, 1), ("DDPM-1000", 1000, 1), ("DDIM-50", 50, 1000), ("DDPM-1000", 1000, 1000)]
    };
    for (name, steps, n) in cases {
        let t0 = Instant::now();
        let mut done = 0;
        while done < n {
            let b = (n - done).min(250);
            let spec = SampleSpec {
                shape: vec![b, lay.slots as i64, lay.dim() as i64],
                device: Device::Cpu,
                seed: done as u64,
                first_room: 0,
                prediction: Prediction::Epsilon,
                x0_clip: 1.0,
                known: None,
            };
            let _ = if steps == 1000 {
                sample(&sched, &hierrel_model::diffusion::Ddpm, &spec, |x, t| net.forward(x, t, None), |_, _| {})
            } else {
                sample(&sched, &Ddim { steps, eta: 1.0 }, &spec, |x, t| net.forward(x, t, None), |_, _| {})
            };
            done += b;
        }
        let dt = t0.elapsed().as_secs_f64();
        println!("| {name} | {n} | {} | {dt:.3} | {:.4} |", n.min(250), dt / n as f64);
    }
}
