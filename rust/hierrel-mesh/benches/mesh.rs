//! Library load, retrieval and export timings (`cargo bench -p hierrel-mesh --bench mesh`).
#![allow(clippy::unwrap_used, clippy::expect_used)] // test and bench code: a failed step is the failure

use hierrel_data::future::shipped_extent_table;
use hierrel_data::synth::{synthesize_with, SynthConfig};
use hierrel_mesh::export::export_glb;
use hierrel_mesh::{Library, RetrievalMode};
use hierrel_scene::RoomType;
use std::path::Path;
use std::time::Instant;

fn median<T>(runs: usize, mut f: impl FnMut() -> T) -> f64 {
    let mut v: Vec<f64> = (0..runs)
        .map(|_| {
            let t = Instant::now();
            std::hint::black_box(f());
            t.elapsed().as_secs_f64()
        })
        .collect();
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let assets = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/library");
    println!("| stage | median | unit |\n|---|---:|---|");
    let load = median(9, || Library::open(&assets).expect("assets/library"));
    println!("| load assets/library (98 .glb + index) | {:.2} | ms |", load * 1e3);
    println!("| build procedural library in memory | {:.2} | ms |", median(9, Library::procedural) * 1e3);
    let lib = Library::procedural();
    let table = shipped_extent_table().expect("table");
    let variants = hierrel_mesh::shape_variants();
    let cfg = SynthConfig { room: RoomType::LivingRoom, count: 200, seed: 1, test_fraction: 0.2 };
    let set = synthesize_with(&cfg, &table, Some(&variants)).expect("synth");
    let objects: Vec<_> = set.scenes.iter().flat_map(|s| s.objects.iter()).collect();
    let per = median(9, || {
        for o in &objects {
            std::hint::black_box(lib.retrieve(
                &o.class,
                &o.feature,
                [o.size[0] * 2.0, o.size[1] * 2.0, o.size[2] * 2.0],
                RetrievalMode::FeatureAndSize,
            ));
        }
    }) / objects.len() as f64;
    println!("| retrieval per object (feature + size, {} objects) | {:.2} | µs |", objects.len(), per * 1e6);
    let mut big = set.scenes.iter().max_by_key(|s| s.objects.len()).expect("room").clone();
    while big.objects.len() < 21 {
        let mut o = big.objects[0].clone();
        o.position[0] += 0.01 * big.objects.len() as f32;
        big.objects.push(o);
    }
    let (bytes, _) = export_glb(&big, &lib, RetrievalMode::Feature);
    println!(
        "| export a 21-object room to .glb ({} KiB) | {:.2} | ms |",
        bytes.len() / 1024,
        median(15, || export_glb(&big, &lib, RetrievalMode::Feature)) * 1e3
    );
}
