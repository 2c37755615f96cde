//! 3D-FRONT / 3D-FUTURE import on fixture files written in the real schema,
//! including real-world quirks: an OBJ whose `mtllib` is missing, invalid furniture,
//! an unknown model, a missing model file, rooms that fail the filters, a truncated
//! scene file.

use hierrel_data::front;
use hierrel_data::npz::{write_npz, NpyArray};
use hierrel_scene::{FeatureSource, RoomType};
use serde_json::json;
use std::collections::BTreeMap;
use std::f64::consts::FRAC_PI_2;
use std::fs;
use std::path::{Path, PathBuf};

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("hierrel-front-{name}-{}", std::process::id()));
    let _ = fs::remove_dir_all(&d);
    fs::create_dir_all(&d).expect("mkdir");
    d
}

/// A 3D-FUTURE model folder: raw_model.obj naming a missing mtllib, a box of the
/// given extents with its base at y = 0.
fn model(root: &Path, jid: &str, ext: [f64; 3], latent: Option<f32>) {
    let d = root.join(jid);
    fs::create_dir_all(&d).expect("mkdir");
    let (x, y, z) = (ext[0] / 2.0, ext[1], ext[2] / 2.0);
    let mut obj = String::from("# exported\nmtllib model.mtl\no part\n");
    for (a, b, c) in
        [(-x, 0.0, -z), (x, 0.0, -z), (x, y, -z), (-x, y, -z), (-x, 0.0, z), (x, 0.0, z), (x, y, z), (-x, y, z)]
    {
        obj.push_str(&format!("v {a} {b} {c}\n"));
    }
    obj.push_str("vt 0 0\nusemtl wood\nf 1/1 2/1 3/1\nf 5/1 6/1 7/1\n");
    fs::write(d.join("raw_model.obj"), obj).expect("obj");
    fs::write(d.join("texture.png"), b"\x89PNG not really").expect("png");
    if let Some(v) = latent {
        let mut a = BTreeMap::new();
        a.insert("latent".to_string(), NpyArray::f32(vec![1, 32], vec![v; 32]));
        write_npz(&d.join("raw_model_norm_pc_lat32.npz"), &a).expect("npz");
    }
}

fn quat_y(theta: f64) -> [f64; 4] {
    [0.0, (theta / 2.0).sin(), 0.0, (theta / 2.0).cos()]
}

fn floor_mesh(uid: &str, w: f64, d: f64) -> serde_json::Value {
    json!({"uid": uid, "jid": "", "type": "Floor", "xyz": [0.0, 0.0, 0.0, w, 0.0, 0.0, w, 0.0, d, 0.0, 0.0, d],
           "normal": [0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0], "uv": [0.0, 0.0, 1.0, 0.0, 1.0, 1.0, 0.0, 1.0],
           "faces": [0, 2, 1, 0, 3, 2], "material": "mat-floor"})
}

fn child(r: &str, id: &str, pos: [f64; 3], yaw: f64) -> serde_json::Value {
    json!({"ref": r, "instanceid": id, "pos": pos, "rot": quat_y(yaw), "scale": [1.0, 1.0, 1.0]})
}

fn library(root: &Path, latents: bool) {
    let l = |v: f32| if latents { Some(v) } else { None };
    model(root, "bed-1", [2.0, 1.0, 2.2], l(0.5));
    model(root, "ns-1", [0.5, 0.5, 0.4], l(-0.25));
    model(root, "wd-1", [1.8, 2.2, 0.6], l(1.0));
    fs::create_dir_all(root.join("broken-1")).expect("mkdir"); // no raw_model.obj
    let info = json!([
        {"model_id": "bed-1", "super-category": "Bed", "category": "King-size Bed", "style": null, "theme": null, "material": null},
        {"model_id": "ns-1", "super-category": "Cabinet/Shelf/Desk", "category": "Nightstand", "style": "Modern", "theme": null, "material": "Wood"},
        {"model_id": "wd-1", "super-category": "Cabinet/Shelf/Desk", "category": "Wardrobe", "style": null, "theme": null, "material": null},
        {"model_id": "broken-1", "super-category": "Cabinet/Shelf/Desk", "category": "Wardrobe", "style": null, "theme": null, "material": null},
        {"model_id": "lamp-1", "super-category": "Lighting", "category": "Floor Lamp", "style": null, "theme": null, "material": null}
    ]);
    fs::write(root.join("model_info.json"), serde_json::to_string(&info).expect("json")).expect("info");
}

fn scene_file(dir: &Path) {
    let s = json!({
        "uid": "scene-a", "jobid": "j", "design_version": "1", "code_version": "1", "north_vector": [0, 1, 0],
        "furniture": [
            {"uid": "f-bed", "jid": "bed-1", "aid": [], "title": "bed", "size": [2.0, 1.0, 2.2], "sourceCategoryId": "x", "valid": true},
            {"uid": "f-ns", "jid": "ns-1", "aid": [], "valid": true},
            {"uid": "f-wd", "jid": "wd-1", "aid": [], "valid": true},
            {"uid": "f-bad", "jid": "bed-1", "aid": [], "valid": false},
            {"uid": "f-unknown", "jid": "not-in-library", "aid": []},
            {"uid": "f-lamp", "jid": "lamp-1", "aid": []},
            {"uid": "f-broken", "jid": "broken-1", "aid": []}
        ],
        "mesh": [floor_mesh("m-floor", 4.0, 4.0), floor_mesh("m-floor2", 3.0, 3.0),
                 {"uid": "m-wall", "jid": "", "type": "WallInner", "xyz": [0.0, 0.0, 0.0], "faces": [], "normal": [], "uv": [], "material": "w"}],
        "material": [{"uid": "mat-floor", "jid": "", "texture": "", "normaltexture": "", "color": [255, 255, 255, 255], "seamWidth": 0, "useColor": true, "normalUVTransform": [1, 0, 0, 0, 1, 0, 0, 0, 1], "contentType": ["material", "floor"]}],
        "scene": {"ref": "-1", "pos": [0, 0, 0], "rot": [0, 0, 0, 1], "scale": [1, 1, 1], "room": [
            {"type": "MasterBedroom", "instanceid": "MasterBedroom-1", "size": 16.0, "pos": [0, 0, 0], "rot": [0, 0, 0, 1], "scale": [1, 1, 1], "empty": 0,
             "children": [
                child("m-floor", "mesh/0", [0.0, 0.0, 0.0], 0.0),
                child("m-wall", "mesh/1", [0.0, 0.0, 0.0], 0.0),
                child("f-bed", "furniture/0", [0.9, 0.0, 2.0], FRAC_PI_2),
                child("f-ns", "furniture/1", [0.3, 0.0, 0.6], FRAC_PI_2),
                child("f-ns", "furniture/2", [0.3, 0.0, 3.4], FRAC_PI_2),
                child("f-wd", "furniture/3", [3.0, 0.0, 3.6], std::f64::consts::PI),
                child("f-bad", "furniture/4", [2.0, 0.0, 2.0], 0.0),
                child("f-unknown", "furniture/5", [2.0, 0.0, 2.0], 0.0),
                child("f-lamp", "furniture/6", [2.0, 0.0, 2.0], 0.0),
                child("f-broken", "furniture/7", [2.0, 0.0, 2.0], 0.0),
                child("f-broken", "furniture/8", [2.5, 0.0, 2.5], 0.0)
             ]},
            {"type": "Bedroom", "instanceid": "Bedroom-4", "children": [
                child("m-floor", "mesh/0", [0.0, 0.0, 0.0], 0.0),
                {"ref": "f-bed", "instanceid": "furniture/0", "pos": [0.9, 0.0, 2.0], "rot": [0.0, 0.0, 0.0, 0.0], "scale": [1.0, 1.0, 1.0]},
                child("f-ns", "furniture/1", [0.3, 0.0, 0.6], FRAC_PI_2),
                child("f-wd", "furniture/2", [3.0, 0.0, 3.6], std::f64::consts::PI)
            ]},
            {"type": "SecondBedroom", "instanceid": "SecondBedroom-2", "size": 9.0, "children": [
                child("m-floor2", "mesh/0", [0.0, 0.0, 0.0], 0.0),
                child("f-bed", "furniture/0", [1.5, 0.0, 1.5], 0.0),
                child("f-ns", "furniture/1", [0.3, 0.0, 0.3], 0.0)
            ]},
            {"type": "LivingRoom", "instanceid": "LivingRoom-3", "children": [child("m-floor", "mesh/0", [0.0, 0.0, 0.0], 0.0)]}
        ]}
    });
    fs::write(dir.join("scene-a.json"), serde_json::to_string_pretty(&s).expect("json")).expect("scene");
    let text = serde_json::to_string(&s).expect("json");
    fs::write(dir.join("scene-truncated.json"), &text[..text.len() / 3]).expect("scene");
}

#[test]
fn imports_real_schema_with_quirks() {
    let root = tmp("quirks");
    let (scenes, future) = (root.join("scenes"), root.join("future"));
    fs::create_dir_all(&scenes).expect("mkdir");
    library(&future, false);
    scene_file(&scenes);
    let (set, report) = front::import(&scenes, &future, RoomType::Bedroom).expect("import");
    assert_eq!(report.files, 2);
    assert_eq!(report.rooms_seen, 3);
    assert_eq!(set.scenes.len(), 1, "{report:?}");
    assert_eq!(report.rejected.len(), 2);
    assert!(report.rejected.iter().any(|r| r.reason.contains("2 objects")), "{:?}", report.rejected);
    // A zero quaternion is no rotation: the room is rejected, not read as yaw 0.
    assert!(
        report.rejected.iter().any(|r| r.room.contains("Bedroom-4") && r.reason.contains("no rotation")),
        "{:?}",
        report.rejected
    );
    // The truncated file and the model without raw_model.obj are reported.
    assert!(report
        .bad_files
        .iter()
        .any(|(p, e)| p.ends_with("scene-truncated.json") && e.contains("scene-truncated.json")));
    assert!(report.bad_files.iter().any(|(p, e)| p.ends_with("broken-1") && e.contains("raw_model.obj")));
    // The broken model is reported once, though two objects use it; both are counted.
    assert_eq!(report.bad_files.iter().filter(|(p, _)| p.ends_with("broken-1")).count(), 1, "{:?}", report.bad_files);
    // Invalid, unknown-model, unmapped-category and broken furniture are skipped.
    assert_eq!(report.objects_skipped, 5);
    let s = &set.scenes[0];
    assert_eq!(s.id, "scene-a_MasterBedroom-1");
    assert_eq!(s.objects.len(), 4);
    let bed = &s.objects[0];
    assert_eq!(bed.class, "double_bed");
    assert_eq!(bed.model_id.as_deref(), Some("bed-1"));
    // Floor 4 x 4 from (0,0): centre (2, 2). Bed at (0.9, 2) → (-1.1, 0).
    assert!((bed.position[0] + 1.1).abs() < 1e-5 && bed.position[2].abs() < 1e-5);
    assert!((bed.position[1] - 0.5).abs() < 1e-5);
    assert_eq!(bed.size, [1.0, 0.5, 1.1]);
    assert!((bed.yaw as f64 - FRAC_PI_2).abs() < 1e-5);
    let wd = &s.objects[3];
    assert_eq!(wd.class, "wardrobe");
    assert!((wd.yaw.abs() as f64 - std::f64::consts::PI).abs() < 1e-5);
    assert!((s.floor.area() - 16.0).abs() < 1e-4);
    assert!(s.collisions(1e-4).is_empty());
    assert_eq!(set.feature_source, FeatureSource::Zero);
    let _ = fs::remove_dir_all(&root);
}

#[test]
fn reads_diffuscene_latents() {
    let root = tmp("latents");
    let (scenes, future) = (root.join("scenes"), root.join("future"));
    fs::create_dir_all(&scenes).expect("mkdir");
    library(&future, true);
    scene_file(&scenes);
    let (set, _) = front::import(&scenes, &future, RoomType::Bedroom).expect("import");
    assert_eq!(set.feature_source, FeatureSource::DiffusceneLatent);
    let s = &set.scenes[0];
    assert!(s.objects[0].feature.iter().all(|v| *v == 0.5));
    assert!(s.objects[1].feature.iter().all(|v| *v == -0.25));
    let _ = fs::remove_dir_all(&root);
}

#[test]
fn missing_model_info_is_a_clear_error() {
    let root = tmp("noinfo");
    fs::create_dir_all(root.join("scenes")).expect("mkdir");
    let e = match front::import(&root.join("scenes"), &root.join("future"), RoomType::Bedroom) {
        Ok(_) => panic!("import without model_info.json succeeded"),
        Err(e) => e.to_string(),
    };
    assert!(e.contains("model_info.json"), "{e}");
    let _ = fs::remove_dir_all(&root);
}

#[test]
fn maps_every_real_category_string() {
    // Every category string of the real 3D-FUTURE table maps or is dropped on purpose.
    let csv = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/3d-future/ModelCategoryMapping.csv");
    let Ok(text) = fs::read_to_string(&csv) else {
        eprintln!("{} not present; skipping", csv.display());
        return;
    };
    let mut cats: Vec<String> =
        text.lines().skip(1).map(|l| hierrel_data::future::split_csv_line(l)[2].clone()).collect();
    cats.sort();
    cats.dedup();
    assert!(cats.len() >= 50);
    let dropped: Vec<&str> = cats
        .iter()
        .filter(|c| hierrel_data::future::category_to_class(RoomType::LivingRoom, c).is_none())
        .map(|c| c.as_str())
        .collect();
    let expected_dropped = [
        "",
        "Bar",
        "Bed Frame",
        "Bunk Bed",
        "Couch Bed",
        "Double Bed",
        "Dressing Chair",
        "Dressing Table",
        "Floor Lamp",
        "Folding chair",
        "Hanging Chair",
        "Kids Bed",
        "King-size Bed",
        "Nightstand",
        "Shoe Cabinet",
        "Single bed",
        "Tea Table",
        "U-shaped Sofa",
        "Wall Lamp",
        "Wine Cooler",
    ];
    let got: Vec<&str> = dropped.iter().copied().filter(|c| !expected_dropped.contains(c)).collect();
    assert!(got.is_empty(), "unexpectedly unmapped living categories: {got:?}");
    for c in [
        "Ceiling Lamp",
        "Pendant Lamp",
        "Sideboard / Side Cabinet / Console",
        "Three-Seat / Multi-person sofa",
        "armchair",
        "Lounge Chair / Book-chair / Computer Chair",
    ] {
        assert!(hierrel_data::future::category_to_class(RoomType::Bedroom, c).is_some(), "{c}");
    }
}
