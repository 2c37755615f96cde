//! Training throughput per denoiser and batch size: the real training step
//! ([`Trainer::train_step`]: diffusion loss per part, the paper's three triplet losses
//! with exact IoU, DiffuScene's box-IoU term, Adam, EMA) on bedrooms, in samples per
//! second, for the presets `small` (version 2: linear attention), `small`, `wide`,
//! `transformer`, `relational`, `transformer_nofeat` (`diffuse_features = false`),
//! `transformer_nofeat_x0` (the shipped bedroom recipe: x0-prediction, loss weights the
//! SNR clipped to [1, 5], triplets ε-balanced), `transformer_nofeat_edm` (the same with
//! EDM's preconditioning on position and size) and — a few steps only — `paper`
//! (`HIERREL_PRESETS=transformer,relational` runs a subset beside `small_v2`).
//!
//! `cargo bench -p hierrel-model --bench architectures` (threads: `HIERREL_THREADS`,
//! default all; `HIERREL_QUICK=1` for batches 32 and 64 only; on the GPU when one is
//! visible, `HIERREL_CPU=1` for the CPU).
#![allow(clippy::unwrap_used, clippy::expect_used)] // test and bench code: a failed step is the failure

use hierrel_model::train::Trainer;
use std::time::Instant;
use tch::Device;

fn device() -> Device {
    if std::env::var("HIERREL_CPU").is_ok() {
        Device::Cpu
    } else {
        hierrel_model::default_device()
    }
}

fn config(preset: &str, batch: usize, threads: usize) -> String {
    // The `[model]` lines: a preset, or the version-2 network by hand (the preset
    // name `small` means version 3's); the prediction variants add to `[train]` and
    // `[losses]` as well.
    let nofeat = "preset = \"transformer\"\ndiffuse_features = false";
    // The shipped bedroom recipe's loss: SNR-in-[1, 5] weights, the triplets ε-balanced.
    let (clip, balance) = ("snr_weight_clip = [1.0, 5.0]", "epsilon_balance = true");
    let (model, train, losses) = match preset {
        "small_v2" => ("[model.denoiser]\npart_dim = 64\nbase = 104\nmults = [1, 2]\nblocks = 1\nheads = 4\nembed = 64\ngroups = 8\nfull_attention = false".to_string(), "", ""),
        // The transformer with the shape feature left out of the diffusion.
        "transformer_nofeat" => (nofeat.to_string(), "", ""),
        "transformer_nofeat_x0" => (format!("{nofeat}\nprediction = \"x0\""), clip, balance),
        "transformer_nofeat_edm" => (format!("{nofeat}\nprediction = \"edm\""), clip, balance),
        p => (format!("preset = \"{p}\""), "", ""),
    };
    format!(
        r#"name = "bench-{preset}"
[data]
room = "bedroom"
synth_count = 400
[model]
{model}
[train]
steps = 1000000
batch = {batch}
lr = 2e-4
threads = {threads}
ema_decay = 0.999
{train}
[losses]
o2r = 0.025
o2o = 0.05
c2c = 0.04
iou = "exact"
alpha_bar_weight = true
collision = 0.5
{losses}
"#
    )
}

fn main() {
    let threads: usize = std::env::var("HIERREL_THREADS").ok().and_then(|v| v.parse().ok()).unwrap_or(0);
    let quick = std::env::var("HIERREL_QUICK").is_ok();
    let dir = std::env::temp_dir().join(format!("hierrel-bench-arch-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let batches: &[usize] = if quick { &[32, 64] } else { &[32, 64, 128, 256] };
    println!("| denoiser | parameters | batch | median step ms | samples/s | ratio to small (v2) at the same batch |");
    println!("|---|---:|---:|---:|---:|---:|");
    let mut base = std::collections::HashMap::new();
    let runs: Vec<(&str, &[usize], usize)> = vec![
        ("small_v2", batches, 12),
        ("small", batches, 12),
        ("wide", batches, 12),
        ("transformer", batches, 12),
        ("relational", batches, 12),
        ("transformer_nofeat", batches, 12),
        ("transformer_nofeat_x0", batches, 12),
        ("transformer_nofeat_edm", batches, 12),
        ("paper", &[32], 3),
    ];
    // HIERREL_PRESETS=a,b: only these (side by side in one run); small_v2 stays in
    // as the reference of the ratio column.
    let only: Option<Vec<String>> =
        std::env::var("HIERREL_PRESETS").ok().map(|v| v.split(',').map(|s| s.trim().to_string()).collect());
    let runs: Vec<_> = runs
        .into_iter()
        .filter(|(p, _, _)| *p == "small_v2" || only.as_ref().is_none_or(|o| o.iter().any(|x| x == p)))
        .collect();
    for (preset, bs, steps) in runs {
        for &batch in bs {
            let cfg = dir.join(format!("{preset}-{batch}.toml"));
            std::fs::write(&cfg, config(preset, batch, threads)).expect("write config");
            let run = dir.join(format!("{preset}-{batch}"));
            let _ = std::fs::remove_dir_all(&run);
            let mut tr = Trainer::open(&cfg, &run, false, device()).expect("open");
            let params = tr.model.card.parameters;
            for _ in 0..2 {
                tr.train_step();
            }
            let mut times: Vec<f64> = (0..steps)
                .map(|_| {
                    let t0 = Instant::now();
                    tr.train_step();
                    t0.elapsed().as_secs_f64()
                })
                .collect();
            times.sort_by(f64::total_cmp);
            let med = times[times.len() / 2];
            let sps = batch as f64 / med;
            if preset == "small_v2" {
                base.insert(batch, sps);
            }
            let ratio = base.get(&batch).map(|b| format!("{:.2}", sps / b)).unwrap_or_else(|| "–".into());
            println!("| {preset} | {params} | {batch} | {:.0} | {sps:.0} | {ratio} |", med * 1e3);
        }
    }
    println!("device: {:?}, threads: {}", device(), tch::get_num_threads());
    let _ = std::fs::remove_dir_all(&dir);
}
