//! Data-layer benchmarks: synthetic generation and 3D-FRONT / ATISS import rates.
//! Run with `cargo bench -p hierrel-data --bench data`; prints a markdown table of
//! medians over repeated runs (single thread).
#![allow(clippy::unwrap_used, clippy::expect_used)] // test and bench code: a failed step is the failure

#[path = "../tests/support/front_fixture.rs"]
mod front_fixture;

use hierrel_data::future::shipped_extent_table;
use hierrel_data::synth::{default_count, synthesize, SynthConfig};
use hierrel_scene::RoomType;
use std::time::Instant;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn time<T>(runs: usize, mut f: impl FnMut() -> T) -> (f64, Vec<f64>) {
    let v: Vec<f64> = (0..runs)
        .map(|_| {
            let t = Instant::now();
            std::hint::black_box(f());
            t.elapsed().as_secs_f64()
        })
        .collect();
    (median(v.clone()), v)
}

fn main() {
    let table = shipped_extent_table().expect("table");
    println!("| stage | rooms | median s | rooms/s | runs (s) |\n|---|---:|---:|---:|---|");
    let row = |name: &str, n: usize, (m, runs): (f64, Vec<f64>)| {
        let r: Vec<String> = runs.iter().map(|x| format!("{x:.3}")).collect();
        println!("| {name} | {n} | {m:.3} | {:.0} | {} |", n as f64 / m, r.join(" "));
    };
    for room in RoomType::ALL {
        let n = default_count(room);
        let cfg = SynthConfig { room, count: n, seed: 0, test_fraction: 0.2 };
        row(&format!("synth {room}"), n, time(7, || synthesize(&cfg, &table).expect("synth")));
    }
    let dir = std::env::temp_dir().join(format!("hierrel-bench-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    for room in [RoomType::Bedroom, RoomType::LivingRoom] {
        let n = default_count(room);
        let set = synthesize(&SynthConfig { room, count: n, seed: 0, test_fraction: 0.2 }, &table).expect("synth");
        let d = dir.join(room.name());
        front_fixture::write_fixture(&set.scenes, &d.join("scenes"), &d.join("future"), [3.0, -2.0]).expect("fixture");
        row(
            &format!("3D-FRONT import {room}"),
            n,
            time(5, || {
                let (s, r) = hierrel_data::front::import(&d.join("scenes"), &d.join("future"), room).expect("import");
                assert_eq!(s.scenes.len(), n, "{r:?}");
            }),
        );
        let a = d.join("atiss");
        row(&format!("ATISS export {room}"), n, time(3, || hierrel_data::atiss::export(&set, &a).expect("export")));
        row(
            &format!("ATISS import {room}"),
            n,
            time(3, || assert_eq!(hierrel_data::atiss::import(&a, room).expect("import").0.scenes.len(), n)),
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
