//! The cost of physical guidance and the settle step at sampling time, side by side
//! with raw sampling in one run: one room at DDIM-50 (batch 1) and 1000 rooms
//! (batch 64), for a shipped unconditional and floor-conditioned model, runs
//! interleaved (raw, guided, raw, guided, ...) so drift hits both alike.
//! Run with `cargo bench -p hierrel-model --bench guidance` (both cores); prints a
//! markdown table of medians and the guided/raw ratio; then raw sampling of the floor
//! model with the floor-support clamp, and with the clamp and the wall snap (both on by
//! default), against neither, the same way (`HIERREL_BENCH_ONLY=clamp` for that table
//! alone).
#![allow(clippy::unwrap_used, clippy::expect_used)] // test and bench code: a failed step is the failure

use hierrel_data::future::shipped_extent_table;
use hierrel_data::synth::{synthesize, SynthConfig};
use hierrel_model::generate::{generate_reported, Request, SamplerChoice};
use hierrel_model::guidance::GuidanceConfig;
use hierrel_model::model::{resolve_model, LayoutModel};
use hierrel_scene::RoomType;
use std::time::Instant;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Median seconds of each request over `runs` interleaved runs (a, b, ..., a, b, ...),
/// so drift hits them alike.
fn interleaved_all(model: &LayoutModel, reqs: &[&Request], runs: usize) -> Vec<f64> {
    let mut times = vec![Vec::new(); reqs.len()];
    for _ in 0..runs {
        for (req, out) in reqs.iter().zip(times.iter_mut()) {
            let t = Instant::now();
            std::hint::black_box(generate_reported(model, req, |_, _| {}).expect("generate"));
            out.push(t.elapsed().as_secs_f64());
        }
    }
    times.into_iter().map(median).collect()
}

/// [`interleaved_all`] of two requests.
fn interleaved(model: &LayoutModel, a: &Request, b: &Request, runs: usize) -> (f64, f64) {
    let t = interleaved_all(model, &[a, b], runs);
    (t[0], t[1])
}

fn main() {
    let quick = std::env::var("HIERREL_BENCH_QUICK").is_ok();
    let table = shipped_extent_table().expect("table");
    let floors =
        synthesize(&SynthConfig { room: RoomType::Bedroom, count: 200, seed: 777, test_fraction: 0.0 }, &table)
            .expect("synth")
            .scenes;
    // HIERREL_BENCH_ONLY=clamp: the floor-clamp table alone.
    let clamp_only = std::env::var("HIERREL_BENCH_ONLY").is_ok_and(|v| v == "clamp");
    println!("| model | rooms | batch | raw median s | guided + settle median s | ratio | runs |");
    println!("|---|---:|---:|---:|---:|---:|---:|");
    let guided_models: &[&str] = if clamp_only { &[] } else { &["bedroom-uncond", "bedroom-floor"] };
    for &name in guided_models {
        let dir = resolve_model(name).expect("shipped model (run from the workspace)");
        let model = LayoutModel::load(&dir, tch::Device::Cpu).expect("load");
        let floor = model.floor_conditioned();
        for (count, batch, runs) in
            [(1usize, 1usize, if quick { 3 } else { 11 }), (1000, 64, if quick { 1 } else { 2 })]
        {
            let base = Request {
                count,
                seed: 1,
                sampler: SamplerChoice::Ddim { steps: 50, eta: 1.0 },
                batch,
                floors: if floor { floors.iter().map(|s| s.floor.clone()).collect() } else { Vec::new() },
                doors: if floor { floors.iter().map(|s| s.doors.clone()).collect() } else { Vec::new() },
                ..Default::default()
            };
            let raw = Request { guidance: GuidanceConfig::none(), ..base.clone() };
            let guided = Request { guidance: GuidanceConfig::default(), ..base };
            let (r, g) = interleaved(&model, &raw, &guided, runs);
            println!("| {name} | {count} | {batch} | {r:.3} | {g:.3} | {:.2} | {runs} |", g / r);
        }
    }
    // The floor-support clamp and the wall snap (both on in raw sampling): raw with the
    // clamp, and with both, against raw with neither.
    println!();
    println!(
        "| model | rooms | batch | raw, neither median s | clamp median s | clamp + snap median s | ratios | runs |"
    );
    println!("|---|---:|---:|---:|---:|---:|---:|---:|");
    let dir = resolve_model("bedroom-floor").expect("shipped model (run from the workspace)");
    let model = LayoutModel::load(&dir, tch::Device::Cpu).expect("load");
    for (count, batch, runs) in [(1usize, 1usize, if quick { 3 } else { 11 }), (1000, 64, if quick { 1 } else { 2 })] {
        let on = Request {
            count,
            seed: 1,
            sampler: SamplerChoice::Ddim { steps: 50, eta: 1.0 },
            batch,
            floors: floors.iter().map(|s| s.floor.clone()).collect(),
            doors: floors.iter().map(|s| s.doors.clone()).collect(),
            guidance: GuidanceConfig::none(),
            ..Default::default()
        };
        let none = GuidanceConfig::none();
        let off =
            Request { guidance: GuidanceConfig { floor_clamp: false, wall_snap: false, ..none.clone() }, ..on.clone() };
        let clamp = Request { guidance: GuidanceConfig { wall_snap: false, ..none }, ..on.clone() };
        let t = interleaved_all(&model, &[&off, &clamp, &on], runs);
        println!(
            "| bedroom-floor | {count} | {batch} | {:.3} | {:.3} | {:.3} | {:.2} / {:.2} | {runs} |",
            t[0],
            t[1],
            t[2],
            t[1] / t[0],
            t[2] / t[0]
        );
    }
}
