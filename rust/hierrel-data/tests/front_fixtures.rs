//! 3D-FRONT / 3D-FUTURE import on fixture files written in the real schema,
//! including real-world quirks: an OBJ whose `mtllib` is missing, invalid furniture,
//! an unknown model, a missing model file, rooms that fail the filters, a truncated
//! scene file.
#![allow(clippy::unwrap_used, clippy::expect_used)] // test and bench code: a failed step is the failure

use hierrel_data::front::{self, ImportOptions, ImportReport, RejectKind};
use hierrel_data::future::ModelBox;
use hierrel_data::npz::{write_npz, NpyArray};
use hierrel_scene::{FeatureSource, RoomType, Split};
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
    assert!(
        report.rejected.iter().any(|r| r.kind == RejectKind::ObjectCount && r.reason.contains("2 objects")),
        "{:?}",
        report.rejected
    );
    // A zero quaternion is no rotation: the room is rejected, not read as yaw 0.
    assert!(
        report.rejected.iter().any(|r| r.room.contains("Bedroom-4")
            && r.kind == RejectKind::Malformed
            && r.reason.contains("no rotation")
            && r.reason.contains("children[1].rot")),
        "{:?}",
        report.rejected
    );
    // The truncated file is reported.
    assert!(report
        .bad_files
        .iter()
        .any(|(p, e)| p.ends_with("scene-truncated.json") && e.contains("scene-truncated.json")));
    // Furniture that is not "valid": true (false, or no key at all) is skipped, so the
    // unmapped lamp, the unknown and the broken model are never looked at.
    assert_eq!(report.objects_skipped, 5);
    assert!(report.bad_files.iter().all(|(p, _)| !p.ends_with("broken-1")), "{:?}", report.bad_files);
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
    assert_eq!(s.split, None);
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

// ---- One test per import rule (issue 17, "Deliver — data import-front") ----------
//
// Each writes a 3D-FUTURE folder and house files in the real shapes, imports them and
// asserts which rooms are kept and which are dropped, and why.

/// The standard models: (jid, category or null, extents).
const MODELS: [(&str, Option<&str>, [f64; 3]); 10] = [
    ("bed", Some("King-size Bed"), [2.0, 1.0, 2.2]),
    ("kbed", Some("Kids Bed"), [1.0, 0.8, 2.0]),
    ("ns", Some("Nightstand"), [0.5, 0.5, 0.4]),
    ("wd", Some("Wardrobe"), [1.8, 2.2, 0.6]),
    ("lamp", Some("Floor Lamp"), [0.4, 1.6, 0.4]),
    ("nullcat", None, [0.5, 0.5, 0.5]),
    ("sofa", Some("Three-Seat / Multi-seat Sofa"), [2.0, 0.9, 0.9]),
    ("ct", Some("Coffee Table"), [1.0, 0.4, 0.6]),
    ("tv", Some("TV Stand"), [1.8, 0.6, 0.4]),
    ("noobj", Some("Wardrobe"), [1.0, 2.0, 0.6]),
];

/// A 3D-FUTURE folder with [`MODELS`] (`noobj` has no raw_model.obj).
fn future_folder(root: &Path) {
    let mut info = Vec::new();
    for (jid, cat, ext) in MODELS {
        if jid == "noobj" {
            fs::create_dir_all(root.join(jid)).expect("mkdir");
            fs::write(root.join(jid).join("texture.png"), b"png").expect("png");
        } else {
            model(root, jid, ext, None);
        }
        info.push(json!({"model_id": jid, "super-category": null, "category": cat, "style": null, "theme": null, "material": null}));
    }
    fs::write(root.join("model_info.json"), serde_json::to_string(&info).expect("json")).expect("info");
}

/// A furniture entry marked valid.
fn furn(uid: &str, jid: &str) -> serde_json::Value {
    json!({"uid": uid, "jid": jid, "aid": [], "title": "", "sourceCategoryId": "x", "valid": true})
}

/// A furniture child at `pos`, yaw 0, scale 1.
fn put(uid: &str, k: usize, pos: [f64; 3]) -> serde_json::Value {
    child(uid, &format!("furniture/{k}"), pos, 0.0)
}

/// A room of `kind` with the house's floor and the given furniture children.
fn room(kind: &str, inst: &str, furniture: Vec<serde_json::Value>) -> serde_json::Value {
    let mut children = vec![child("floor", "mesh/0", [0.0; 3], 0.0)];
    children.extend(furniture);
    json!({"type": kind, "instanceid": inst, "size": 16.0, "pos": [0, 0, 0], "rot": [0, 0, 0, 1], "scale": [1, 1, 1], "empty": 0, "children": children})
}

/// A good bedroom's children: a bed, two nightstands, a wardrobe.
fn bedroom_children() -> Vec<serde_json::Value> {
    vec![
        put("f-bed", 0, [1.5, 0.0, 2.0]),
        put("f-ns", 1, [0.3, 0.0, 0.5]),
        put("f-ns", 2, [3.0, 0.0, 0.5]),
        put("f-wd", 3, [2.0, 0.0, 3.6]),
    ]
}

/// A good living/dining room's children: a sofa, a coffee table, a TV stand.
fn living_children() -> Vec<serde_json::Value> {
    vec![put("f-sofa", 0, [2.0, 0.0, 0.6]), put("f-ct", 1, [2.0, 0.0, 2.0]), put("f-tv", 2, [2.0, 0.0, 3.7])]
}

/// Every standard model as valid furniture `f-<jid>`.
fn all_furniture() -> Vec<serde_json::Value> {
    MODELS.iter().map(|(jid, _, _)| furn(&format!("f-{jid}"), jid)).collect()
}

/// Writes a house file: `furniture`, a 4 × 4 m floor mesh `floor`, `rooms`.
fn house(dir: &Path, name: &str, furniture: Vec<serde_json::Value>, rooms: Vec<serde_json::Value>) {
    let doc = json!({
        "uid": format!("uid-of-{name}"), "jobid": "j", "design_version": "1", "code_version": "1", "north_vector": [0, 1, 0],
        "furniture": furniture,
        "mesh": [floor_mesh("floor", 4.0, 4.0),
                 {"uid": "wall", "jid": "", "type": "WallInner", "xyz": [0.0, 0.0, 0.0, 0.0, 2.8, 0.0, 4.0, 0.0, 0.0], "faces": [0, 1, 2], "normal": [], "uv": [], "material": "w"}],
        "material": [],
        "scene": {"ref": "-1", "pos": [0, 0, 0], "rot": [0, 0, 0, 1], "scale": [1, 1, 1], "room": rooms}
    });
    fs::create_dir_all(dir).expect("mkdir");
    fs::write(dir.join(name), serde_json::to_string_pretty(&doc).expect("json")).expect("house");
}

fn run(root: &Path, room: RoomType, opts: &ImportOptions) -> (hierrel_scene::SceneSet, ImportReport) {
    front::import_with(&root.join("scenes"), &root.join("future"), room, opts).expect("import")
}

fn kept(set: &hierrel_scene::SceneSet) -> Vec<&str> {
    let mut v: Vec<&str> = set.scenes.iter().map(|s| s.id.as_str()).collect();
    v.sort();
    v
}

/// (room id, reason) of every rejected room, sorted.
fn dropped(report: &ImportReport) -> Vec<(&str, RejectKind)> {
    let mut v: Vec<(&str, RejectKind)> = report.rejected.iter().map(|r| (r.room.as_str(), r.kind)).collect();
    v.sort();
    v
}

fn setup(name: &str) -> PathBuf {
    let root = tmp(name);
    future_folder(&root.join("future"));
    root
}

#[test]
fn rule1_unmapped_or_null_category_drops_the_whole_room() {
    let root = setup("rule1");
    let mut f = all_furniture();
    f.push(furn("f-ghost", "not-in-model-info"));
    let with = |uid: &str| {
        let mut c = bedroom_children();
        c.push(put(uid, 9, [1.0, 0.0, 1.0]));
        c
    };
    house(
        &root.join("scenes"),
        "h.json",
        f,
        vec![
            room("MasterBedroom", "MasterBedroom-1", bedroom_children()),
            room("Bedroom", "Bedroom-2", with("f-lamp")),
            room("Bedroom", "Bedroom-3", with("f-nullcat")),
            room("Bedroom", "Bedroom-4", with("f-ghost")),
            // A sofa maps in bedrooms (to "sofa"), a coffee table too.
            room("Bedroom", "Bedroom-5", with("f-ct")),
        ],
    );
    let (set, report) = run(&root, RoomType::Bedroom, &ImportOptions::default());
    assert_eq!(kept(&set), ["h_Bedroom-5", "h_MasterBedroom-1"]);
    assert_eq!(
        dropped(&report),
        [
            ("h_Bedroom-2", RejectKind::UnmappedCategory),
            ("h_Bedroom-3", RejectKind::UnmappedCategory),
            ("h_Bedroom-4", RejectKind::UnmappedCategory)
        ]
    );
    let why = |id: &str| report.rejected.iter().find(|r| r.room == id).map(|r| r.reason.clone()).unwrap_or_default();
    assert!(why("h_Bedroom-2").contains("'Floor Lamp'"), "{}", why("h_Bedroom-2"));
    assert!(why("h_Bedroom-3").contains("null category"), "{}", why("h_Bedroom-3"));
    assert!(why("h_Bedroom-4").contains("model_info.json does not list"), "{}", why("h_Bedroom-4"));
    assert_eq!(report.counts(), [(RejectKind::UnmappedCategory, 3)]);
    // The kept rooms hold every valid item, none skipped.
    let r5 = set.scenes.iter().find(|s| s.id == "h_Bedroom-5").expect("kept");
    assert_eq!(r5.objects.len(), 5);
    let _ = fs::remove_dir_all(&root);
}

#[test]
fn rule1_scale_bounds_are_checked_over_every_valid_item() {
    let root = setup("rule1-scale");
    let scaled = |uid: &str, s: f64| json!({"ref": uid, "instanceid": "furniture/9", "pos": [1.0, 0.0, 1.0], "rot": [0, 0, 0, 1], "scale": [1.0, s, 1.0]});
    let mut f = all_furniture();
    f.push(json!({"uid": "f-lamp-invalid", "jid": "lamp", "valid": false}));
    let with = |c: serde_json::Value| {
        let mut v = bedroom_children();
        v.push(c);
        v
    };
    house(
        &root.join("scenes"),
        "h.json",
        f,
        vec![
            // An unmapped valid item with a scale of 6: the scale check comes first.
            room("Bedroom", "Bedroom-1", with(scaled("f-lamp", 6.0))),
            // A mapped item scaled below 1e-5.
            room("Bedroom", "Bedroom-2", with(scaled("f-ns", 1e-6))),
            // An invalid item's scale is not looked at.
            room("Bedroom", "Bedroom-3", with(scaled("f-lamp-invalid", 6.0))),
            // The bounds themselves are allowed.
            room("Bedroom", "Bedroom-4", with(scaled("f-ns", 5.0))),
        ],
    );
    let (set, report) = run(&root, RoomType::Bedroom, &ImportOptions::default());
    assert_eq!(kept(&set), ["h_Bedroom-3", "h_Bedroom-4"]);
    assert_eq!(dropped(&report), [("h_Bedroom-1", RejectKind::Scale), ("h_Bedroom-2", RejectKind::Scale)]);
    assert!(report.rejected[0].reason.contains("f-lamp"), "{:?}", report.rejected);
    let _ = fs::remove_dir_all(&root);
}

#[test]
fn rule2_furniture_without_valid_true_is_skipped() {
    let root = setup("rule2");
    let f = vec![
        furn("f-bed", "bed"),
        furn("f-wd", "wd"),
        json!({"uid": "f-ns", "jid": "ns", "aid": []}), // no "valid": skipped
        json!({"uid": "f-ns-false", "jid": "ns", "valid": false}), // skipped
        json!({"uid": "f-ns-null", "jid": "ns", "valid": null}), // skipped
        furn("f-ns-ok", "ns"),
    ];
    let children = |ns: &[&str]| {
        let mut v = vec![put("f-bed", 0, [1.5, 0.0, 2.0]), put("f-wd", 1, [2.0, 0.0, 3.6])];
        v.extend(ns.iter().enumerate().map(|(k, u)| put(u, 2 + k, [0.3, 0.0, 0.5])));
        v
    };
    house(
        &root.join("scenes"),
        "h.json",
        f,
        vec![
            room("Bedroom", "Bedroom-1", children(&["f-ns-ok", "f-ns", "f-ns-false", "f-ns-null"])),
            // Only two valid objects are left: too few.
            room("Bedroom", "Bedroom-2", children(&["f-ns", "f-ns-false"])),
        ],
    );
    let (set, report) = run(&root, RoomType::Bedroom, &ImportOptions::default());
    assert_eq!(kept(&set), ["h_Bedroom-1"]);
    assert_eq!(set.scenes[0].objects.len(), 3);
    assert_eq!(dropped(&report), [("h_Bedroom-2", RejectKind::ObjectCount)]);
    assert_eq!(report.objects_skipped, 5);
    let _ = fs::remove_dir_all(&root);
}

#[test]
fn rule3_room_types_by_atiss_substring_rule() {
    let root = setup("rule3");
    let bed = ["Bedroom", "MasterBedroom", "SecondBedroom", "KidsRoom", "ElderlyRoom", "NannyRoom"];
    let living = ["LivingRoom", "LivingDiningRoom", "DiningRoom", "Library"];
    let mut rooms: Vec<serde_json::Value> =
        bed.iter().map(|k| room(k, &format!("{k}-1"), bedroom_children())).collect();
    rooms.extend(living.iter().map(|k| room(k, &format!("{k}-1"), living_children())));
    house(&root.join("scenes"), "h.json", all_furniture(), rooms);
    let (b, rb) = run(&root, RoomType::Bedroom, &ImportOptions::default());
    assert_eq!(kept(&b), ["h_Bedroom-1", "h_MasterBedroom-1", "h_SecondBedroom-1"]);
    assert_eq!(rb.rooms_seen, 3, "KidsRoom, ElderlyRoom and NannyRoom are no bedrooms");
    let (l, _) = run(&root, RoomType::LivingRoom, &ImportOptions::default());
    assert_eq!(kept(&l), ["h_LivingDiningRoom-1", "h_LivingRoom-1"]);
    let (d, _) = run(&root, RoomType::DiningRoom, &ImportOptions::default());
    assert_eq!(kept(&d), ["h_DiningRoom-1", "h_LivingDiningRoom-1"]);
    for (t, r, want) in [
        ("masterbedroom", RoomType::Bedroom, true),
        ("KidsRoom", RoomType::Bedroom, false),
        ("ElderlyRoom", RoomType::Bedroom, false),
        ("NannyRoom", RoomType::Bedroom, false),
        ("LivingDiningRoom", RoomType::LivingRoom, true),
        ("LivingDiningRoom", RoomType::DiningRoom, true),
        ("DiningRoom", RoomType::LivingRoom, false),
    ] {
        assert_eq!(front::room_type_matches(r, t), want, "{t} as {r}");
    }
    let _ = fs::remove_dir_all(&root);
}

#[test]
fn rule4_rooms_deduplicated_by_instanceid_across_files() {
    let root = setup("rule4");
    let scenes = root.join("scenes");
    let one_object = vec![put("f-bed", 0, [1.5, 0.0, 2.0])];
    let no_bed =
        vec![put("f-ns", 0, [0.3, 0.0, 0.5]), put("f-ns", 1, [3.0, 0.0, 0.5]), put("f-wd", 2, [2.0, 0.0, 3.6])];
    // File names sort a < b < c: the first copy that is a room at all wins.
    house(
        &scenes,
        "a.json",
        all_furniture(),
        vec![
            room("MasterBedroom", "MasterBedroom-7", bedroom_children()),
            // One valid object: ATISS makes no room of it, so it takes no id.
            room("Bedroom", "Bedroom-8", one_object),
            // A room that fails a later filter still takes its id.
            room("SecondBedroom", "SecondBedroom-9", no_bed),
        ],
    );
    house(
        &scenes,
        "b.json",
        all_furniture(),
        vec![
            room("MasterBedroom", "MasterBedroom-7", bedroom_children()),
            room("Bedroom", "Bedroom-8", bedroom_children()),
            room("SecondBedroom", "SecondBedroom-9", bedroom_children()),
        ],
    );
    // The same instanceid in a room of another type takes the id too.
    house(&scenes, "c.json", all_furniture(), vec![room("LivingRoom", "LivingRoom-1", living_children())]);
    house(&scenes, "d.json", all_furniture(), vec![room("MasterBedroom", "LivingRoom-1", bedroom_children())]);
    let (set, report) = run(&root, RoomType::Bedroom, &ImportOptions::default());
    assert_eq!(kept(&set), ["a_MasterBedroom-7", "b_Bedroom-8"]);
    assert_eq!(
        dropped(&report),
        [
            ("a_Bedroom-8", RejectKind::ObjectCount),
            ("a_SecondBedroom-9", RejectKind::NoBed),
            ("b_MasterBedroom-7", RejectKind::Duplicate),
            ("b_SecondBedroom-9", RejectKind::Duplicate),
            ("d_LivingRoom-1", RejectKind::Duplicate)
        ]
    );
    let dup = report.rejected.iter().find(|r| r.room == "b_MasterBedroom-7").expect("dup");
    assert!(dup.reason.contains("a.json") && dup.file.ends_with("b.json"), "{dup:?}");
    assert_eq!(report.rooms_seen, 7);
    let _ = fs::remove_dir_all(&root);
}

#[test]
fn rule4_room_id_is_house_file_stem_and_instanceid() {
    let root = setup("rule4-id");
    // ATISS's json_path is the file name up to its first dot; the house's own "uid"
    // field is not used.
    house(
        &root.join("scenes"),
        "0003d406-5f27.v2.json",
        all_furniture(),
        vec![room("Bedroom", "Bedroom-17", bedroom_children())],
    );
    let (set, _) = run(&root, RoomType::Bedroom, &ImportOptions::default());
    assert_eq!(kept(&set), ["0003d406-5f27_Bedroom-17"]);
    let _ = fs::remove_dir_all(&root);
}

/// Four bedrooms in one house, for the list rules.
fn four_bedrooms(root: &Path) {
    let mut f = all_furniture();
    f.push(furn("f-kbed", "kbed"));
    let kids =
        vec![put("f-kbed", 0, [1.0, 0.0, 2.0]), put("f-ns", 1, [0.3, 0.0, 0.5]), put("f-wd", 2, [2.0, 0.0, 3.6])];
    house(
        &root.join("scenes"),
        "h.json",
        f,
        vec![
            room("MasterBedroom", "MasterBedroom-1", bedroom_children()),
            room("Bedroom", "Bedroom-2", bedroom_children()),
            room("SecondBedroom", "SecondBedroom-3", bedroom_children()),
            room("Bedroom", "Bedroom-4", kids),
        ],
    );
}

#[test]
fn rule5_split_csv_decides_rooms_and_their_splits() {
    let root = setup("rule5-splits");
    four_bedrooms(&root);
    let csv = root.join("bedroom_threed_front_splits.csv");
    // ATISS's file: `instanceid,split`, no header; a full room id is taken too; a
    // line with another split value is ignored.
    fs::write(&csv, "MasterBedroom-1,train\nBedroom-2,val\r\nh_SecondBedroom-3,test\nid,split\nBedroom-9,train\n\n")
        .expect("csv");
    let splits = front::read_splits(&csv).expect("splits");
    assert_eq!((splits.len(), splits.ignored_lines), (4, 1));
    let opts = ImportOptions { splits: Some(splits), ..Default::default() };
    let (set, report) = run(&root, RoomType::Bedroom, &opts);
    assert_eq!(kept(&set), ["h_Bedroom-2", "h_MasterBedroom-1", "h_SecondBedroom-3"]);
    assert_eq!(dropped(&report), [("h_Bedroom-4", RejectKind::NotInSplit)]);
    let split = |id: &str| set.scenes.iter().find(|s| s.id == id).and_then(|s| s.split);
    assert_eq!(split("h_MasterBedroom-1"), Some(Split::Train));
    assert_eq!(split("h_Bedroom-2"), Some(Split::Val));
    assert_eq!(split("h_SecondBedroom-3"), Some(Split::Test));
    // A room in two splits is an error naming both lines.
    fs::write(&csv, "Bedroom-2,train\nBedroom-2,test\n").expect("csv");
    let e = front::read_splits(&csv).expect_err("conflict").to_string();
    assert!(e.contains("line 2") && e.contains("line 1") && e.contains("Bedroom-2"), "{e}");
    fs::write(&csv, "a\tb\n").expect("csv");
    assert!(front::read_splits(&csv).is_err());
    let _ = fs::remove_dir_all(&root);
}

#[test]
fn rule5_invalid_rooms_list_drops_its_rooms() {
    let root = setup("rule5-invalid");
    four_bedrooms(&root);
    let txt = root.join("invalid_threed_front_rooms.txt");
    fs::write(&txt, "SecondBedroom-6080\nBedroom-2\n\n  MasterBedroom-1  \n").expect("txt");
    let opts = ImportOptions { invalid_rooms: Some(front::read_id_list(&txt).expect("list")), ..Default::default() };
    let (set, report) = run(&root, RoomType::Bedroom, &opts);
    assert_eq!(kept(&set), ["h_Bedroom-4", "h_SecondBedroom-3"]);
    assert_eq!(
        dropped(&report),
        [("h_Bedroom-2", RejectKind::InvalidRoom), ("h_MasterBedroom-1", RejectKind::InvalidRoom)]
    );
    let _ = fs::remove_dir_all(&root);
}

#[test]
fn rule5_blacklist_drops_rooms_using_a_listed_model() {
    let root = setup("rule5-black");
    four_bedrooms(&root);
    let txt = root.join("black_list.txt");
    fs::write(&txt, "04bb0dd5-b86a-42bf-93c9-b5710faa9e57\nkbed\n").expect("txt");
    let opts = ImportOptions { blacklist: Some(front::read_id_list(&txt).expect("list")), ..Default::default() };
    let (set, report) = run(&root, RoomType::Bedroom, &opts);
    assert_eq!(kept(&set), ["h_Bedroom-2", "h_MasterBedroom-1", "h_SecondBedroom-3"]);
    assert_eq!(dropped(&report), [("h_Bedroom-4", RejectKind::Blacklisted)]);
    assert!(report.rejected[0].reason.contains("'kbed'"), "{:?}", report.rejected);
    let _ = fs::remove_dir_all(&root);
}

#[test]
fn rule5_without_lists_every_room_is_kept_with_no_split() {
    let root = setup("rule5-none");
    four_bedrooms(&root);
    let (set, report) = run(&root, RoomType::Bedroom, &ImportOptions::default());
    assert_eq!(set.scenes.len(), 4, "{report:?}");
    assert!(set.scenes.iter().all(|s| s.split.is_none()));
    let _ = fs::remove_dir_all(&root);
}

#[test]
fn rule6_height_filter_on_box_corners() {
    let root = setup("rule6-height");
    let at = |y: f64| {
        let mut c = bedroom_children();
        // The wardrobe (2.2 m tall, base at y = 0 in its model) placed at height y.
        c[3] = put("f-wd", 3, [2.0, y, 3.6]);
        c
    };
    house(
        &root.join("scenes"),
        "h.json",
        all_furniture(),
        vec![
            room("Bedroom", "Bedroom-1", at(0.0)),
            room("Bedroom", "Bedroom-2", at(-0.004)), // bottom corner within -0.005
            room("Bedroom", "Bedroom-3", at(-0.01)),  // centre well inside, bottom below
            room("Bedroom", "Bedroom-4", at(1.79)),   // top at 3.99 m
            room("Bedroom", "Bedroom-5", at(1.81)),   // top at 4.01 m
        ],
    );
    let (set, report) = run(&root, RoomType::Bedroom, &ImportOptions::default());
    assert_eq!(kept(&set), ["h_Bedroom-1", "h_Bedroom-2", "h_Bedroom-4"]);
    assert_eq!(dropped(&report), [("h_Bedroom-3", RejectKind::Height), ("h_Bedroom-5", RejectKind::Height)]);
    let _ = fs::remove_dir_all(&root);
}

#[test]
fn rule6_up_to_13_objects_in_bedrooms_and_21_in_living_rooms() {
    let root = setup("rule6-count");
    let bedroom = |n: usize| {
        let mut c = vec![put("f-bed", 0, [1.5, 0.0, 2.0])];
        c.extend((1..n).map(|k| put("f-ns", k, [0.3, 0.0, 0.5])));
        c
    };
    let living = |n: usize| (0..n).map(|k| put("f-ct", k, [2.0, 0.0, 2.0])).collect::<Vec<_>>();
    house(
        &root.join("scenes"),
        "h.json",
        all_furniture(),
        vec![
            room("Bedroom", "Bedroom-3", bedroom(3)),
            room("Bedroom", "Bedroom-13", bedroom(13)),
            room("Bedroom", "Bedroom-14", bedroom(14)),
            room("Bedroom", "Bedroom-2", bedroom(2)),
            room("LivingRoom", "LivingRoom-21", living(21)),
            room("LivingRoom", "LivingRoom-22", living(22)),
        ],
    );
    let (set, report) = run(&root, RoomType::Bedroom, &ImportOptions::default());
    assert_eq!(kept(&set), ["h_Bedroom-13", "h_Bedroom-3"]);
    assert_eq!(dropped(&report), [("h_Bedroom-14", RejectKind::ObjectCount), ("h_Bedroom-2", RejectKind::ObjectCount)]);
    let (set, report) = run(&root, RoomType::LivingRoom, &ImportOptions::default());
    assert_eq!(kept(&set), ["h_LivingRoom-21"]);
    assert_eq!(dropped(&report), [("h_LivingRoom-22", RejectKind::ObjectCount)]);
    let _ = fs::remove_dir_all(&root);
}

#[test]
fn rule6_translations_recentred_on_the_floor_centre_in_y_too() {
    let root = setup("rule6-centre");
    let scenes = root.join("scenes");
    let mut c = bedroom_children();
    c[0] = put("f-bed", 0, [1.5, 0.5, 2.0]);
    house(&scenes, "h.json", all_furniture(), vec![room("Bedroom", "Bedroom-1", c)]);
    // Raise the floor mesh to y = 0.5 (a floor slab on a raised level).
    let path = scenes.join("h.json");
    let mut doc: serde_json::Value = serde_json::from_str(&fs::read_to_string(&path).expect("read")).expect("json");
    for (k, v) in doc["mesh"][0]["xyz"].as_array_mut().expect("xyz").iter_mut().enumerate() {
        if k % 3 == 1 {
            *v = json!(0.5);
        }
    }
    fs::write(&path, doc.to_string()).expect("write");
    let (set, report) = run(&root, RoomType::Bedroom, &ImportOptions::default());
    assert_eq!(kept(&set), ["h_Bedroom-1"], "{report:?}");
    let bed = &set.scenes[0].objects[0];
    // Bed box y 0.5..1.5 in the world, the floor at 0.5: centre 0.5 above the floor.
    assert!((bed.position[1] - 0.5).abs() < 1e-6, "{:?}", bed.position);
    // x, z as before: centre of the 4 × 4 floor is (2, 2).
    assert!((bed.position[0] + 0.5).abs() < 1e-6 && bed.position[2].abs() < 1e-6, "{:?}", bed.position);
    let _ = fs::remove_dir_all(&root);
}

#[test]
fn rule7_missing_raw_model_drops_its_room_and_is_reported() {
    let root = setup("rule7");
    let mut c = bedroom_children();
    c[3] = put("f-noobj", 3, [2.0, 0.0, 3.6]);
    let mut c2 = c.clone();
    c2[3] = put("f-noobj", 3, [1.0, 0.0, 3.6]);
    house(
        &root.join("scenes"),
        "h.json",
        all_furniture(),
        vec![
            room("Bedroom", "Bedroom-1", c),
            room("Bedroom", "Bedroom-2", c2),
            room("Bedroom", "Bedroom-3", bedroom_children()),
        ],
    );
    let (set, report) = run(&root, RoomType::Bedroom, &ImportOptions::default());
    assert_eq!(kept(&set), ["h_Bedroom-3"]);
    assert_eq!(
        dropped(&report),
        [("h_Bedroom-1", RejectKind::MissingModel), ("h_Bedroom-2", RejectKind::MissingModel)]
    );
    assert!(report.rejected[0].reason.contains("raw_model.obj"), "{:?}", report.rejected);
    // The model folder is reported once, though two rooms use it.
    let bad: Vec<_> = report.bad_files.iter().filter(|(p, _)| p.ends_with("noobj")).collect();
    assert_eq!(bad.len(), 1, "{:?}", report.bad_files);
    let _ = fs::remove_dir_all(&root);
}

/// A 3D-FUTURE folder of `n` box models `m<k>` and one house using every model.
fn many_models(root: &Path, n: usize) {
    let future = root.join("future");
    let mut info = Vec::new();
    for k in 0..n {
        let jid = format!("m{k:05}");
        model(&future, &jid, [0.5, 0.5, 0.4], None);
        info.push(json!({"model_id": jid, "category": "Nightstand"}));
    }
    fs::write(future.join("model_info.json"), serde_json::to_string(&info).expect("json")).expect("info");
}

fn bounds_of_all(root: &Path, n: usize) -> (Vec<ModelBox>, usize, usize) {
    let mut lib = front::FutureLibrary::open(&root.join("future")).expect("open");
    let b = (0..n).map(|k| lib.bounds(&format!("m{k:05}")).expect("box")).collect();
    lib.save_cache().expect("save");
    (b, lib.box_cache().reads, lib.box_cache().hits)
}

#[test]
fn rule8_box_cache_makes_the_second_open_read_no_obj() {
    let root = tmp("rule8");
    many_models(&root, 300);
    let (first, reads, hits) = bounds_of_all(&root, 300);
    assert_eq!((reads, hits), (300, 0));
    let cache = root.join("future").join(hierrel_data::future::BOX_CACHE_FILE);
    assert!(cache.is_file());
    let (second, reads, hits) = bounds_of_all(&root, 300);
    assert_eq!((reads, hits), (0, 300));
    assert_eq!(first, second);
    // The import reports it, and the rooms are the same.
    future_folder(&root.join("future"));
    house(&root.join("scenes"), "h.json", all_furniture(), vec![room("Bedroom", "Bedroom-1", bedroom_children())]);
    let (a, ra) = run(&root, RoomType::Bedroom, &ImportOptions::default());
    let (b, rb) = run(&root, RoomType::Bedroom, &ImportOptions::default());
    assert_eq!((ra.models_read, rb.models_read, rb.models_cached), (3, 0, 3));
    assert_eq!(rb.box_cache.as_deref(), Some(cache.as_path()));
    assert_eq!(a.scenes, b.scenes);
    let _ = fs::remove_dir_all(&root);
}

#[test]
fn rule8_box_cache_rereads_a_changed_obj() {
    let root = tmp("rule8-changed");
    many_models(&root, 3);
    let (first, _, _) = bounds_of_all(&root, 3);
    assert_eq!(first[1], ([-0.25, 0.0, -0.2], [0.25, 0.5, 0.2]));
    let obj = root.join("future").join("m00001").join("raw_model.obj");
    // A different size: read again.
    model(&root.join("future"), "m00001", [1.5, 0.5, 0.4], None);
    let (b, reads, hits) = bounds_of_all(&root, 3);
    assert_eq!((reads, hits), (1, 2));
    assert_eq!(b[1], ([-0.75, 0.0, -0.2], [0.75, 0.5, 0.2]));
    // The same size, another modification time: read again too.
    let before = fs::read_to_string(&obj).expect("read");
    let text = before.replace("v 0.75 ", "v 0.85 ");
    assert_eq!(text.len(), before.len());
    fs::write(&obj, &text).expect("write");
    let f = fs::File::options().write(true).open(&obj).expect("open");
    f.set_modified(std::time::SystemTime::UNIX_EPOCH + std::time::Duration::from_secs(1_000_000)).expect("mtime");
    drop(f);
    let (c, reads, _) = bounds_of_all(&root, 3);
    assert_eq!(reads, 1);
    assert_eq!(c[1].1[0], 0.85);
    let _ = fs::remove_dir_all(&root);
}

#[test]
fn rule8_a_corrupt_or_lying_box_cache_is_ignored_and_rebuilt() {
    let root = tmp("rule8-corrupt");
    many_models(&root, 3);
    let (good, _, _) = bounds_of_all(&root, 3);
    let cache = root.join("future").join(hierrel_data::future::BOX_CACHE_FILE);
    let text = fs::read_to_string(&cache).expect("cache");
    // Truncated: ignored, every OBJ read, the cache rewritten whole.
    fs::write(&cache, &text[..text.len() / 2]).expect("cut");
    let mut lib = front::FutureLibrary::open(&root.join("future")).expect("open");
    assert_eq!(lib.box_cache().ignored.len(), 1);
    assert_eq!(lib.bounds("m00000").expect("box"), good[0]);
    assert_eq!(lib.box_cache().reads, 1);
    lib.save_cache().expect("save");
    let v: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(&cache).expect("cache")).expect("valid JSON again");
    assert_eq!(v["format"], "hierrel.box_cache");
    // An entry with the file's fingerprint but an impossible box is not trusted.
    let (_, _, _) = bounds_of_all(&root, 3);
    let mut v: serde_json::Value = serde_json::from_str(&fs::read_to_string(&cache).expect("cache")).expect("json");
    v["models"]["m00002"]["min"] = json!([9.0, 9.0, 9.0]);
    v["models"]["m00001"]["max"] = json!(null);
    fs::write(&cache, v.to_string()).expect("write");
    let (b, reads, hits) = bounds_of_all(&root, 3);
    assert_eq!((reads, hits), (2, 1));
    assert_eq!(b, good);
    let _ = fs::remove_dir_all(&root);
}

/// The full 3D-FUTURE size (16,563 models): the second open and lookup of every box
/// takes under 2 s. Slow to set up (16 k folders): `cargo test -- --ignored`.
#[test]
#[ignore]
fn rule8_full_size_folder_second_open_under_2_s() {
    let root = tmp("rule8-full");
    let n = 16_563;
    many_models(&root, n);
    let t = std::time::Instant::now();
    let (_, reads, _) = bounds_of_all(&root, n);
    let first = t.elapsed().as_secs_f64();
    let t = std::time::Instant::now();
    let (_, reads2, hits) = bounds_of_all(&root, n);
    let second = t.elapsed().as_secs_f64();
    eprintln!(
        "{n} models: first open {first:.2} s ({reads} OBJ read), second {second:.2} s ({reads2} read, {hits} cached)"
    );
    assert_eq!((reads2, hits), (0, n));
    assert!(second < 2.0, "second open took {second:.2} s");
    let _ = fs::remove_dir_all(&root);
}

#[test]
fn rule9_obj_reader_takes_what_real_3d_future_files_hold() {
    // mtllib naming a missing file, runs of spaces and tabs, 1e-05 numbers, f a/b/c,
    // CRLF line ends, comments (also after the numbers), a byte-order mark.
    let obj = "\u{feff}# Blender v2.79 OBJ File\r\nmtllib model.mtl\r\no mesh0\r\nv  -0.5   0.0\t-1e-05\r\nv 0.5 1.25E+00 0.25 # corner\r\n\
               v 1e-05 0.5 -0.25\r\nvt 0.0 0.0\r\nvn 0 1 0\r\nusemtl material_0\r\ns off\r\nf 1/1/1 2/1/1 3/1/1\r\nf 1//1 2//1 3//1\r\n";
    let p = Path::new("raw_model.obj");
    let (lo, hi) = hierrel_data::future::parse_obj_bounds(obj, p).expect("bounds");
    assert_eq!(lo, [-0.5, 0.0, -0.25]);
    assert_eq!(hi, [0.5, 1.25, 0.25]);
    // Lone CR line ends (old exporters) are line ends too, not one long line.
    let cr = "v 0 0 0\rv 2 3 4\rf 1 2 1\r";
    assert_eq!(hierrel_data::future::parse_obj_bounds(cr, p).expect("cr"), ([0.0; 3], [2.0, 3.0, 4.0]));
    // A broken vertex names its line.
    let e = hierrel_data::future::parse_obj_bounds("v 0 0 0\r\nv 1 x 2\r\n", p).expect_err("bad").to_string();
    assert!(e.contains("line 2"), "{e}");
    // And through the importer's folder reader (the mtllib file is absent there).
    let root = tmp("rule9");
    let d = root.join("m1");
    fs::create_dir_all(&d).expect("mkdir");
    fs::write(d.join("raw_model.obj"), obj).expect("obj");
    fs::write(root.join("model_info.json"), r#"[{"model_id": "m1", "category": "Nightstand"}]"#).expect("info");
    let mut lib = front::FutureLibrary::open(&root).expect("open");
    assert_eq!(lib.bounds("m1").expect("box"), (lo, hi));
    let _ = fs::remove_dir_all(&root);
}

#[test]
fn bad_input_a_malformed_entry_drops_only_its_room() {
    let root = setup("bad-entry");
    let mut f = all_furniture();
    f.push(json!({"uid": "f-valid-yes", "jid": "ns", "valid": "yes"}));
    f.push(json!({"uid": "f-jid-num", "jid": 42, "valid": true}));
    f.push(json!({"jid": "ns", "valid": true})); // no uid: no room can use it
    let with = |c: serde_json::Value| {
        let mut v = bedroom_children();
        v.push(c);
        v
    };
    house(
        &root.join("scenes"),
        "h.json",
        f,
        vec![
            room("Bedroom", "Bedroom-1", bedroom_children()),
            // A child whose pos has two numbers (a fixed-size array failure that used to
            // fail the whole house file).
            room(
                "Bedroom",
                "Bedroom-2",
                with(
                    json!({"ref": "f-ns", "instanceid": "furniture/9", "pos": [1.0, 0.0], "rot": [0, 0, 0, 1], "scale": [1, 1, 1]}),
                ),
            ),
            room(
                "Bedroom",
                "Bedroom-3",
                with(
                    json!({"ref": "f-ns", "instanceid": "furniture/9", "pos": [1.0, 0.0, 1.0], "rot": [0, 0, 0, 1], "scale": "big"}),
                ),
            ),
            room("Bedroom", "Bedroom-4", with(json!({"instanceid": "furniture/9", "pos": [1.0, 0.0, 1.0]}))),
            room("Bedroom", "Bedroom-5", with(put("f-valid-yes", 9, [1.0, 0.0, 1.0]))),
            room("Bedroom", "Bedroom-6", with(put("f-jid-num", 9, [1.0, 0.0, 1.0]))),
            room("SecondBedroom", "SecondBedroom-7", bedroom_children()),
        ],
    );
    let (set, report) = run(&root, RoomType::Bedroom, &ImportOptions::default());
    assert_eq!(kept(&set), ["h_Bedroom-1", "h_SecondBedroom-7"]);
    assert!(report.bad_files.is_empty(), "{:?}", report.bad_files);
    assert_eq!(report.counts(), [(RejectKind::Malformed, 5)]);
    let why = |id: &str| {
        let r = report.rejected.iter().find(|r| r.room == id).expect(id);
        assert!(r.file.ends_with("h.json"));
        r.reason.clone()
    };
    for (id, field) in [
        ("h_Bedroom-2", "scene.room[1].children[5].pos"),
        ("h_Bedroom-3", "scene.room[2].children[5].scale"),
        ("h_Bedroom-4", "scene.room[3].children[5].ref"),
        ("h_Bedroom-5", "furniture[10].valid"),
        ("h_Bedroom-6", "furniture[11].jid"),
    ] {
        assert!(why(id).contains(field), "{id}: {}", why(id));
    }
    assert!(why("h_Bedroom-2").contains("3 finite numbers"), "{}", why("h_Bedroom-2"));
    assert!(report.warnings.iter().any(|w| w.contains("furniture[12].uid")), "{:?}", report.warnings);
    let _ = fs::remove_dir_all(&root);
}
