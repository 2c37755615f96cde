//! Triplet extraction on any valid scene: no panic, and no output triangle below
//! the minimum area, for every O2O variant.
#![no_main]
use hierrel_relations::triplet::{triangle_area, Layout};
use hierrel_relations::{extract, O2oMethod, TripletConfig, MIN_AREA};
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let Ok(scene) = hierrel_scene::io::scene_from_json(Path::new("fuzz.json"), text) else { return };
    if scene.objects.len() > 40 {
        return;
    }
    let layout = Layout::from_scene(&scene);
    for o2o in [O2oMethod::PointLinks, O2oMethod::Delaunay, O2oMethod::WeightedDelaunay, O2oMethod::TwoNearest] {
        let rt = extract(&scene, &TripletConfig { o2o, ..Default::default() });
        for t in &rt.triplets {
            let tri = layout.triangle(t, &rt.regions);
            assert!(triangle_area(&tri) >= MIN_AREA || tri.iter().any(|p| !p.is_finite()));
        }
    }
});
