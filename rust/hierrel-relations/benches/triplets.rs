//! Triplet extraction rate on the default synthetic bedroom and living-room sets,
//! side by side with the reference Python pipeline (`bench/triplets_ref.py`: scipy,
//! scikit-learn, shapely, triangle) in the same run. Run with
//! `make bench` (installs the reference's packages) or
//! `cargo bench -p hierrel-relations --bench triplets` (set HIERREL_PYTHON to a
//! Python with those packages; without one only the Rust side is measured).
#![allow(clippy::unwrap_used, clippy::expect_used)] // test and bench code: a failed step is the failure

use hierrel_data::future::shipped_extent_table;
use hierrel_data::synth::{default_count, synthesize, SynthConfig};
use hierrel_relations::cache::extract_all;
use hierrel_relations::triplet::Kind;
use hierrel_relations::TripletConfig;
use hierrel_scene::RoomType;
use std::path::Path;
use std::process::Command;
use std::time::Instant;

fn main() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let python = std::env::var("HIERREL_PYTHON").ok().or_else(|| {
        let p = root.join(".venv/bin/python");
        p.exists().then(|| p.to_string_lossy().into_owned())
    });
    let table = shipped_extent_table().expect("table");
    let cfg = TripletConfig::default();
    let dir = std::env::temp_dir().join(format!("hierrel-tbench-{}", std::process::id()));
    println!("| set | rooms | hierrel median s | hierrel rooms/s | reference rooms/s | ratio | O2R / O2O / C2C (hierrel) | O2R / O2O / C2C (reference) |");
    println!("|---|---:|---:|---:|---:|---:|---|---|");
    for room in [RoomType::Bedroom, RoomType::LivingRoom] {
        let n = default_count(room);
        let set = synthesize(&SynthConfig { room, count: n, seed: 0, test_fraction: 0.2 }, &table).expect("synth");
        let mut runs: Vec<f64> = Vec::new();
        let mut rooms = Vec::new();
        for _ in 0..7 {
            let t = Instant::now();
            rooms = std::hint::black_box(extract_all(&set.scenes, &cfg).expect("rooms the extractor takes"));
            runs.push(t.elapsed().as_secs_f64());
        }
        runs.sort_by(f64::total_cmp);
        let med = runs[runs.len() / 2];
        let count = |k: Kind| rooms.iter().map(|r| r.count(k)).sum::<usize>();
        let ours = format!("{} / {} / {}", count(Kind::O2R), count(Kind::O2O), count(Kind::C2C));
        let (mut ref_rate, mut ref_counts) = (f64::NAN, "not run (no Python with bench/requirements.txt)".to_string());
        if let Some(py) = &python {
            let path = dir.join(room.name()).join("scenes.json");
            hierrel_scene::io::save_scene_set(&path, &set).expect("write");
            let out = Command::new(py).arg(root.join("bench/triplets_ref.py")).arg(&path).output();
            match out {
                Ok(o) if o.status.success() => {
                    // Triangle prints its own diagnostics on stdout; the result is the last line.
                    let text = String::from_utf8_lossy(&o.stdout);
                    let v: serde_json::Value =
                        serde_json::from_str(text.lines().last().unwrap_or("")).expect("reference JSON");
                    ref_rate = v["rooms_per_s"].as_f64().unwrap_or(f64::NAN);
                    ref_counts = format!("{} / {} / {}", v["o2r"], v["o2o"], v["c2c"]);
                }
                Ok(o) => {
                    ref_counts =
                        format!("reference failed: {}", String::from_utf8_lossy(&o.stderr).lines().last().unwrap_or(""))
                }
                Err(e) => ref_counts = format!("reference not started: {e}"),
            }
        }
        let rate = n as f64 / med;
        println!(
            "| {room} | {n} | {med:.3} | {rate:.0} | {ref_rate:.0} | {:.0}x | {ours} | {ref_counts} |",
            rate / ref_rate
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
