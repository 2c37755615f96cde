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

mod cache;
mod rules;
mod schema;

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

/// The good bedroom's children with one more.
fn bedroom_children_and(extra: serde_json::Value) -> Vec<serde_json::Value> {
    let mut v = bedroom_children();
    v.push(extra);
    v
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
