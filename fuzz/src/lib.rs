//! The checks of the fuzz targets, one function per parser: any bytes give a value
//! or an error, never a panic, and what parses holds its invariants. The libFuzzer
//! targets (`fuzz_targets/`, feature `libfuzzer`) call them; `tests/corpus.rs` runs
//! them on stable over the committed seeds and seeded mutations of them (`make test`).

use hierrel_data::front::{import_scene_text, FutureLibrary, ImportReport};
use hierrel_relations::triplet::{triangle_area, Layout};
use hierrel_relations::{extract, O2oMethod, TripletConfig, MIN_AREA};
use hierrel_scene::RoomType;
use std::path::Path;

/// Every target: its name (the seed folder under `seeds/`) and its check.
pub const TARGETS: [(&str, fn(&[u8])); 9] = [
    ("scene_json", scene_json),
    ("front_scene", front_scene),
    ("npz", npz),
    ("triplets", triplets),
    ("obj", obj),
    ("model_info", model_info),
    ("train_config", train_config),
    ("model_card", model_card),
    ("safetensors", safetensors),
];

/// Scene and scene-set JSON: a parsed scene renders, round-trips and its collision
/// test runs.
pub fn scene_json(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let p = Path::new("fuzz.json");
    if let Ok(scene) = hierrel_scene::io::scene_from_json(p, text) {
        let again = hierrel_scene::io::scene_to_json(&scene);
        let back = hierrel_scene::io::scene_from_json(p, &again).expect("round trip");
        assert_eq!(back.objects.len(), scene.objects.len());
        let _ = hierrel_scene::render::render_fid(&scene, 64);
        let _ = scene.collisions(1e-6);
        let _ = hierrel_scene::io::file_stem(&scene.id);
    }
    let _ = hierrel_scene::io::scene_set_from_json(p, text);
}

/// 3D-FRONT scene JSON, read as every room type.
pub fn front_scene(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let mut lib = FutureLibrary::empty(Path::new("/nonexistent-3d-future"));
    for room in RoomType::ALL {
        let mut report = ImportReport::default();
        let _ = import_scene_text(Path::new("fuzz.json"), text, room, &mut lib, &mut report);
    }
}

/// `.npz` archives and `.npy` arrays.
pub fn npz(data: &[u8]) {
    let _ = hierrel_data::npz::parse_npy(data, "fuzz");
    let _ = hierrel_data::npz::read_npz_bytes(data, Path::new("fuzz.npz"));
}

/// Triplet extraction on any valid scene the extractor takes: no triangle below the
/// minimum area, for every O2O variant.
pub fn triplets(data: &[u8]) {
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
}

/// 3D-FUTURE `raw_model.obj`: a parsed mesh's faces index its vertices; the
/// importer's box reader gives finite, ordered bounds.
pub fn obj(data: &[u8]) {
    let text = String::from_utf8_lossy(data);
    if let Ok(m) = hierrel_mesh::library::parse_obj(&text, Path::new("raw_model.obj")) {
        let n = m.positions.len() as u32;
        assert!(m.indices.iter().all(|i| *i < n), "face index past the vertices");
    }
    if let Ok((lo, hi)) = hierrel_data::future::parse_obj_bounds(&text, Path::new("raw_model.obj")) {
        assert!((0..3).all(|k| lo[k].is_finite() && hi[k].is_finite() && lo[k] <= hi[k]), "bounds {lo:?} {hi:?}");
    }
}

/// 3D-FUTURE `model_info.json`.
pub fn model_info(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let _ = hierrel_data::future::parse_model_info(text, Path::new("model_info.json"));
}

/// Training configurations (TOML): a configuration that passes its checks writes back
/// to TOML that parses to the same text again, and names a network that can be sized.
pub fn train_config(data: &[u8]) {
    use hierrel_config::train::TrainConfig;
    let Ok(text) = std::str::from_utf8(data) else { return };
    let p = Path::new("config.toml");
    if let Ok(cfg) = TrainConfig::from_toml(p, text) {
        cfg.model.denoiser_config().expect("a checked configuration names a valid network");
        let again = toml::to_string(&cfg).expect("a checked configuration writes as TOML");
        let back = TrainConfig::from_toml(p, &again).expect("its TOML reads back");
        assert_eq!(toml::to_string(&back).expect("TOML"), again, "TOML round trip");
    }
}

/// Model cards (`model.json`): a card that passes its checks has the slot layout of its
/// room type, a valid network, and round-trips through JSON.
pub fn model_card(data: &[u8]) {
    use hierrel_config::model::ModelCard;
    let Ok(text) = std::str::from_utf8(data) else { return };
    let p = Path::new("model.json");
    if let Ok(card) = ModelCard::from_json(p, text) {
        let layout = card.layout();
        assert_eq!((card.slots, card.dim), (layout.slots, layout.dim()));
        card.model.denoiser_config_for(&card.encoding()).expect("a checked card names a valid network");
        let again = serde_json::to_string(&card).expect("JSON");
        let back = ModelCard::from_json(p, &again).expect("its JSON reads back");
        assert_eq!(serde_json::to_string(&back).expect("JSON"), again, "JSON round trip");
    }
}

/// Safetensors headers: a header that passes its checks describes tensors that tile
/// the data exactly, each as long as its shape and dtype say.
pub fn safetensors(data: &[u8]) {
    let Ok(h) = hierrel_config::safetensors::parse(data, data.len() as u64) else { return };
    let total: u64 = h.tensors.iter().map(|t| t.end - t.begin).sum();
    assert_eq!(h.data_start + total, data.len() as u64, "tensors tile the data");
    assert!(h.tensors.windows(2).all(|w| w[0].name < w[1].name), "names sorted and unique");
    for t in &h.tensors {
        assert!(t.end <= data.len() as u64 - h.data_start);
        assert!(h.get(&t.name).is_some());
    }
}
