//! 3D-FRONT scene import: scene JSON + 3D-FUTURE models → hierrel scenes, with the
//! ATISS room filters.
//!
//! Per room of the wanted type (`scene.room[].type`: bedrooms are `Bedroom`,
//! `MasterBedroom`, `SecondBedroom`, `KidsRoom`; living rooms `LivingRoom`,
//! `LivingDiningRoom`; dining rooms `DiningRoom`, `LivingDiningRoom`), every child
//! referencing valid furniture whose 3D-FUTURE category maps to a class becomes an
//! object: the model's local box (from `raw_model.obj`) × the child's scale, turned
//! by `yaw = 2·atan2(q_y, q_w)`, moved to `pos`. The floor is the room's `Floor`
//! meshes (world coordinates); everything is then expressed relative to the floor's
//! bounding-box centre. Filters (ATISS): 3 to max-slots objects, a bed in bedrooms,
//! a floor within 6×6 m (bedroom) or 12×12 m, object centres 0 ≤ y ≤ 4 m, child
//! scales within [1e-5, 5].

use crate::future::{category_to_class, obj_bounds, read_latent32, read_model_info};
use crate::DataError;
use hierrel_scene::{FeatureSource, FloorPlan, RoomType, Scene, SceneObject, SceneSet};
use serde::Deserialize;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

#[derive(Debug, Deserialize)]
struct FrontScene {
    uid: String,
    #[serde(default)]
    furniture: Vec<FrontFurniture>,
    #[serde(default)]
    mesh: Vec<FrontMesh>,
    scene: FrontSceneTree,
}

#[derive(Debug, Deserialize)]
struct FrontFurniture {
    uid: String,
    #[serde(default)]
    jid: Option<String>,
    #[serde(default)]
    valid: Option<bool>,
}

#[derive(Debug, Deserialize)]
struct FrontMesh {
    uid: String,
    #[serde(rename = "type", default)]
    kind: String,
    #[serde(default)]
    xyz: Vec<f64>,
    #[serde(default)]
    faces: Vec<i64>,
}

#[derive(Debug, Deserialize)]
struct FrontSceneTree {
    #[serde(default)]
    room: Vec<FrontRoom>,
}

#[derive(Debug, Deserialize)]
struct FrontRoom {
    #[serde(rename = "type", default)]
    kind: String,
    #[serde(default)]
    instanceid: String,
    #[serde(default)]
    children: Vec<FrontChild>,
}

#[derive(Debug, Deserialize)]
struct FrontChild {
    #[serde(rename = "ref")]
    reference: String,
    #[serde(default)]
    pos: Option<[f64; 3]>,
    #[serde(default)]
    rot: Option<[f64; 4]>,
    #[serde(default)]
    scale: Option<[f64; 3]>,
}

/// Does a 3D-FRONT room type string belong to `room`?
pub fn room_type_matches(room: RoomType, front_type: &str) -> bool {
    let t = front_type.to_ascii_lowercase();
    match room {
        RoomType::Bedroom => matches!(t.as_str(), "bedroom" | "masterbedroom" | "secondbedroom" | "kidsroom"),
        RoomType::LivingRoom => matches!(t.as_str(), "livingroom" | "livingdiningroom"),
        RoomType::DiningRoom => matches!(t.as_str(), "diningroom" | "livingdiningroom"),
    }
}

/// A model's local axis-aligned box `(min, max)`.
type ModelBox = ([f64; 3], [f64; 3]);

/// The 3D-FUTURE side: categories by model id, model folders, cached boxes.
pub struct FutureLibrary {
    root: PathBuf,
    category: HashMap<String, String>,
    boxes: HashMap<String, Result<ModelBox, String>>,
    latents: HashMap<String, Option<[f32; 32]>>,
}

impl FutureLibrary {
    /// Opens a 3D-FUTURE folder holding `model_info.json` and one folder per model.
    /// A library with no models (every furniture reference is then skipped).
    pub fn empty(root: &Path) -> Self {
        Self { root: root.to_path_buf(), category: HashMap::new(), boxes: HashMap::new(), latents: HashMap::new() }
    }

    pub fn open(root: &Path) -> Result<Self, DataError> {
        let info = read_model_info(&root.join("model_info.json"))?;
        let category = info.into_iter().filter_map(|m| m.category.map(|c| (m.model_id, c))).collect();
        Ok(Self { root: root.to_path_buf(), category, boxes: HashMap::new(), latents: HashMap::new() })
    }

    fn bounds(&mut self, jid: &str) -> Result<([f64; 3], [f64; 3]), String> {
        let root = &self.root;
        self.boxes
            .entry(jid.to_string())
            .or_insert_with(|| obj_bounds(&root.join(jid).join("raw_model.obj")).map_err(|e| e.to_string()))
            .clone()
    }

    fn latent(&mut self, jid: &str) -> Option<[f32; 32]> {
        let root = &self.root;
        *self.latents.entry(jid.to_string()).or_insert_with(|| read_latent32(&root.join(jid)).ok().flatten())
    }
}

/// Why a room was left out, for the import report.
#[derive(Debug, Clone, PartialEq)]
pub struct Rejected {
    pub file: PathBuf,
    pub room: String,
    pub reason: String,
}

/// Counters of one import.
#[derive(Debug, Default, Clone, PartialEq)]
pub struct ImportReport {
    pub files: usize,
    pub bad_files: Vec<(PathBuf, String)>,
    pub rooms_seen: usize,
    pub rejected: Vec<Rejected>,
    pub objects_skipped: usize,
    pub objects_without_latent: usize,
}

/// Imports the rooms of type `room` from one scene file.
pub fn import_scene_file(
    path: &Path,
    room: RoomType,
    lib: &mut FutureLibrary,
    report: &mut ImportReport,
) -> Result<Vec<Scene>, DataError> {
    let text = std::fs::read_to_string(path).map_err(|e| DataError::io(path, e))?;
    import_scene_text(path, &text, room, lib, report)
}

/// [`import_scene_file`] on the file's text; `path` names it in errors.
pub fn import_scene_text(
    path: &Path,
    text: &str,
    room: RoomType,
    lib: &mut FutureLibrary,
    report: &mut ImportReport,
) -> Result<Vec<Scene>, DataError> {
    let de = &mut serde_json::Deserializer::from_str(text);
    let scene: FrontScene = serde_path_to_error::deserialize(de).map_err(|e| {
        DataError::field(path, &e.path().to_string(), &format!("the 3D-FRONT scene schema: {}", e.inner()))
    })?;
    let furniture: HashMap<&str, &FrontFurniture> = scene.furniture.iter().map(|f| (f.uid.as_str(), f)).collect();
    let meshes: HashMap<&str, &FrontMesh> = scene.mesh.iter().map(|m| (m.uid.as_str(), m)).collect();
    let mut out = Vec::new();
    for r in scene.scene.room.iter().filter(|r| room_type_matches(room, &r.kind)) {
        report.rooms_seen += 1;
        let id = format!("{}_{}", scene.uid, r.instanceid);
        match import_room(&id, r, &furniture, &meshes, room, lib, report) {
            Ok(s) => out.push(s),
            Err(reason) => report.rejected.push(Rejected { file: path.to_path_buf(), room: id, reason }),
        }
    }
    Ok(out)
}

fn import_room(
    id: &str,
    r: &FrontRoom,
    furniture: &HashMap<&str, &FrontFurniture>,
    meshes: &HashMap<&str, &FrontMesh>,
    room: RoomType,
    lib: &mut FutureLibrary,
    report: &mut ImportReport,
) -> Result<Scene, String> {
    // Floor triangles, world (x, z).
    let mut polys: Vec<Vec<[f64; 2]>> = Vec::new();
    for c in &r.children {
        let Some(m) = meshes.get(c.reference.as_str()) else { continue };
        if m.kind != "Floor" {
            continue;
        }
        if m.xyz.len() % 3 != 0 || m.xyz.iter().any(|v| !v.is_finite()) {
            return Err(format!("floor mesh '{}': field 'xyz' must hold finite x, y, z triples", m.uid));
        }
        let nv = (m.xyz.len() / 3) as i64;
        for t in m.faces.chunks_exact(3) {
            if t.iter().any(|&i| i < 0 || i >= nv) {
                return Err(format!("floor mesh '{}': field 'faces' has an index outside 0..{nv}", m.uid));
            }
            polys.push(t.iter().map(|&i| [m.xyz[i as usize * 3], m.xyz[i as usize * 3 + 2]]).collect());
        }
    }
    if polys.is_empty() {
        return Err("no Floor mesh".into());
    }
    let all: Vec<glam::DVec2> = polys.iter().flatten().map(|p| glam::DVec2::new(p[0], p[1])).collect();
    let (lo, hi) = hierrel_scene::geometry::bounds(&all);
    let ext = hi - lo;
    let lim = room.max_floor_extent();
    if ext.x > lim || ext.y > lim {
        return Err(format!("floor {:.2} x {:.2} m exceeds the {lim} x {lim} m limit", ext.x, ext.y));
    }
    let center = (lo + hi) * 0.5;
    let mut objects = Vec::new();
    let mut missing_latent = 0;
    for c in &r.children {
        let Some(f) = furniture.get(c.reference.as_str()) else { continue };
        let Some(jid) = f.jid.as_deref().filter(|j| !j.is_empty()) else {
            report.objects_skipped += 1;
            continue;
        };
        if f.valid == Some(false) {
            report.objects_skipped += 1;
            continue;
        }
        let Some(class) = lib.category.get(jid).and_then(|cat| category_to_class(room, cat)) else {
            report.objects_skipped += 1;
            continue;
        };
        let (Some(pos), Some(rot), Some(scale)) = (c.pos, c.rot, c.scale) else {
            return Err(format!("furniture '{}' lacks pos, rot or scale", f.uid));
        };
        if pos.iter().chain(&rot).chain(&scale).any(|v| !v.is_finite()) {
            return Err(format!("furniture '{}': pos/rot/scale must be finite", f.uid));
        }
        if rot.iter().map(|v| v * v).sum::<f64>().sqrt() < 1e-6 {
            return Err(format!(
                "furniture '{}': rot {rot:?} is no rotation (expected a unit quaternion x, y, z, w)",
                f.uid
            ));
        }
        if scale.iter().any(|s| *s < 1e-5 || *s > 5.0) {
            return Err(format!("furniture '{}': scale {scale:?} outside [1e-5, 5]", f.uid));
        }
        let (bmin, bmax) = match lib.bounds(jid) {
            Ok(b) => b,
            Err(e) => {
                report.objects_skipped += 1;
                // One report per broken model file, however many objects use it.
                let file = lib.root.join(jid);
                if !report.bad_files.iter().any(|(f, _)| *f == file) {
                    report.bad_files.push((file, e));
                }
                continue;
            }
        };
        let half = [0, 1, 2].map(|k| (bmax[k] - bmin[k]) * 0.5 * scale[k]);
        let local_c = [0, 1, 2].map(|k| (bmax[k] + bmin[k]) * 0.5 * scale[k]);
        let yaw = hierrel_scene::geometry::wrap_angle(2.0 * rot[1].atan2(rot[3]));
        let (s, co) = yaw.sin_cos();
        let world =
            [pos[0] + co * local_c[0] + s * local_c[2], pos[1] + local_c[1], pos[2] - s * local_c[0] + co * local_c[2]];
        if !(0.0..=4.0).contains(&world[1]) {
            return Err(format!("furniture '{}' centre at height {:.2} m, outside 0..4 m", f.uid, world[1]));
        }
        if half.iter().any(|h| *h <= 0.0) {
            return Err(format!("furniture '{}' ({jid}) has a zero-size box", f.uid));
        }
        let feature = lib.latent(jid);
        if feature.is_none() {
            missing_latent += 1;
        }
        objects.push(SceneObject {
            class: class.to_string(),
            size: half.map(|h| h as f32),
            position: [(world[0] - center.x) as f32, world[1] as f32, (world[2] - center.y) as f32],
            yaw: yaw as f32,
            feature: feature.unwrap_or([0.0; 32]),
            model_id: Some(jid.to_string()),
        });
    }
    let n = objects.len();
    if n < 3 || n > room.max_objects() {
        return Err(format!("{n} objects, outside 3..={}", room.max_objects()));
    }
    if room == RoomType::Bedroom
        && !objects.iter().any(|o| matches!(o.class.as_str(), "double_bed" | "single_bed" | "kids_bed"))
    {
        return Err("no bed".into());
    }
    report.objects_without_latent += missing_latent;
    let floor = FloorPlan {
        polygons: polys
            .iter()
            .map(|p| p.iter().map(|v| [(v[0] - center.x) as f32, (v[1] - center.y) as f32]).collect())
            .collect(),
    };
    let scene = Scene {
        id: id.to_string(),
        room_type: room,
        floor,
        doors: vec![],
        ceiling_height: hierrel_scene::DEFAULT_CEILING_M,
        objects,
        feature_source: if missing_latent == 0 { FeatureSource::DiffusceneLatent } else { FeatureSource::Zero },
        split: None,
    };
    scene.validate().map_err(|e| format!("field '{}': {}", e.field, e.expected))?;
    Ok(scene)
}

/// Imports every `*.json` scene file under `scenes_dir`. Bad files and rejected
/// rooms are reported; the good rooms are kept.
pub fn import(scenes_dir: &Path, future_dir: &Path, room: RoomType) -> Result<(SceneSet, ImportReport), DataError> {
    let mut lib = FutureLibrary::open(future_dir)?;
    let mut files: Vec<PathBuf> = std::fs::read_dir(scenes_dir)
        .map_err(|e| DataError::io(scenes_dir, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "json"))
        .collect();
    files.sort();
    let mut report = ImportReport::default();
    let mut scenes = Vec::new();
    for f in &files {
        report.files += 1;
        match import_scene_file(f, room, &mut lib, &mut report) {
            Ok(s) => scenes.extend(s),
            Err(e) => report.bad_files.push((f.clone(), e.to_string())),
        }
    }
    let fs = if !scenes.is_empty() && scenes.iter().all(|s| s.feature_source == FeatureSource::DiffusceneLatent) {
        FeatureSource::DiffusceneLatent
    } else {
        for s in &mut scenes {
            if s.feature_source != FeatureSource::DiffusceneLatent {
                continue;
            }
            // A mixed set cannot claim latents for some rooms only: zero them all.
            s.feature_source = FeatureSource::Zero;
            for o in &mut s.objects {
                o.feature = [0.0; 32];
            }
        }
        FeatureSource::Zero
    };
    for s in &mut scenes {
        s.feature_source = fs.clone();
    }
    Ok((
        SceneSet {
            room_type: room,
            feature_source: fs,
            provenance: format!("3D-FRONT {} + 3D-FUTURE {}", scenes_dir.display(), future_dir.display()),
            scenes,
        },
        report,
    ))
}

/// Writes scenes in the 3D-FRONT schema with a matching 3D-FUTURE folder, for
/// tests and benchmarks of the importer at real sizes: one scene file per room,
/// one unit-box model per class (`raw_model.obj` naming a missing `model.mtl`),
/// objects scaled to their boxes, and every room shifted by `offset` in world
/// coordinates (the importer must re-centre it).
pub fn write_fixture(
    scenes: &[Scene],
    scenes_dir: &Path,
    future_dir: &Path,
    offset: [f64; 2],
) -> Result<(), DataError> {
    use serde_json::json;
    let write = |p: &Path, bytes: &[u8]| hierrel_scene::io::atomic_write(p, bytes).map_err(DataError::from);
    let mut classes: Vec<&str> = scenes.iter().flat_map(|s| s.objects.iter().map(|o| o.class.as_str())).collect();
    classes.sort();
    classes.dedup();
    let mut info = Vec::new();
    for c in &classes {
        let jid = format!("unit-{c}");
        let mut obj = String::from("mtllib model.mtl\n");
        for (x, y, z) in [
            (-0.5, 0.0, -0.5),
            (0.5, 0.0, -0.5),
            (0.5, 1.0, -0.5),
            (-0.5, 1.0, -0.5),
            (-0.5, 0.0, 0.5),
            (0.5, 0.0, 0.5),
            (0.5, 1.0, 0.5),
            (-0.5, 1.0, 0.5),
        ] {
            obj.push_str(&format!("v {x} {y} {z}\n"));
        }
        obj.push_str("f 1 2 3 4\nf 5 6 7 8\n");
        write(&future_dir.join(&jid).join("raw_model.obj"), obj.as_bytes())?;
        let category = front_category(c);
        info.push(json!({"model_id": jid, "super-category": null, "category": category, "style": null, "theme": null, "material": null}));
    }
    write(&future_dir.join("model_info.json"), serde_json::to_string(&info).unwrap_or_default().as_bytes())?;
    let stems = hierrel_scene::io::file_stems(scenes.iter().map(|s| s.id.as_str()))
        .map_err(|e| DataError::field(scenes_dir, "scenes", &format!("rooms with their own ids ({e})")))?;
    for (s, stem) in scenes.iter().zip(&stems) {
        let (verts, faces) = s.floor.triangulate();
        let xyz: Vec<f64> = verts.iter().flat_map(|v| [v.x + offset[0], 0.0, v.y + offset[1]]).collect();
        let flat: Vec<usize> = faces.iter().flatten().copied().collect();
        let mut furniture = Vec::new();
        let mut children = vec![
            json!({"ref": "floor-0", "instanceid": "mesh/0", "pos": [0, 0, 0], "rot": [0, 0, 0, 1], "scale": [1, 1, 1]}),
        ];
        for (i, o) in s.objects.iter().enumerate() {
            let uid = format!("furn-{i}");
            furniture.push(json!({"uid": uid, "jid": format!("unit-{}", o.class), "aid": [], "valid": true}));
            let half = o.yaw as f64 * 0.5;
            children.push(json!({
                "ref": uid, "instanceid": format!("furniture/{i}"),
                "pos": [o.position[0] as f64 + offset[0], (o.position[1] - o.size[1]) as f64, o.position[2] as f64 + offset[1]],
                "rot": [0.0, half.sin(), 0.0, half.cos()],
                "scale": [2.0 * o.size[0] as f64, 2.0 * o.size[1] as f64, 2.0 * o.size[2] as f64],
            }));
        }
        let kind = match s.room_type {
            RoomType::Bedroom => "MasterBedroom",
            RoomType::LivingRoom => "LivingRoom",
            RoomType::DiningRoom => "DiningRoom",
        };
        let doc = json!({
            "uid": s.id, "furniture": furniture,
            "mesh": [{"uid": "floor-0", "jid": "", "type": "Floor", "xyz": xyz, "faces": flat, "normal": [], "uv": [], "material": ""}],
            "material": [],
            "scene": {"ref": "-1", "pos": [0, 0, 0], "rot": [0, 0, 0, 1], "scale": [1, 1, 1],
                      "room": [{"type": kind, "instanceid": "room-0", "children": children}]},
        });
        write(&scenes_dir.join(format!("{stem}.json")), serde_json::to_string(&doc).unwrap_or_default().as_bytes())?;
    }
    Ok(())
}

/// A real 3D-FUTURE category string that maps to `class` (for fixtures).
pub fn front_category(class: &str) -> &'static str {
    match class {
        "double_bed" => "King-size Bed",
        "single_bed" => "Single bed",
        "kids_bed" => "Kids Bed",
        "bookshelf" => "Bookcase / jewelry Armoire",
        "chair" | "lounge_chair" => "Lounge Chair / Cafe Chair / Office Chair",
        "table" | "corner_side_table" => "Corner/Side Table",
        "cabinet" => "Drawer Chest / Corner cabinet",
        "children_cabinet" => "Children Cabinet",
        "stool" => "Footstool / Sofastool / Bed End Stool / Stool",
        "sofa" | "multi_seat_sofa" => "Three-Seat / Multi-seat Sofa",
        "console_table" => "Sideboard / Side Cabinet / Console Table",
        "chinese_chair" => "Classic Chinese Chair",
        "loveseat_sofa" => "Loveseat Sofa",
        "l_shaped_sofa" => "L-shaped Sofa",
        "lazy_sofa" => "Lazy Sofa",
        "chaise_longue_sofa" => "Chaise Longue Sofa",
        "round_end_table" => "Round End Table",
        "wine_cabinet" => "Wine Cabinet",
        "dining_chair" => "Dining Chair",
        "dining_table" => "Dining Table",
        "armchair" => "armchair",
        "ceiling_lamp" => "Ceiling Lamp",
        "pendant_lamp" => "Pendant Lamp",
        "coffee_table" => "Coffee Table",
        "desk" => "Desk",
        "dressing_chair" => "Dressing Chair",
        "dressing_table" => "Dressing Table",
        "nightstand" => "Nightstand",
        "shelf" => "Shelf",
        "tv_stand" => "TV Stand",
        "wardrobe" => "Wardrobe",
        _ => "Others",
    }
}
