//! 3D-FRONT scene import: house JSON files + a 3D-FUTURE folder → hierrel rooms,
//! with ATISS's room set (its `parse_threed_front_scenes` and the
//! `threed_front_{bedroom,livingroom,diningroom}` filter chains; see docs/data.md
//! for the rules beside ATISS's).
//!
//! Per house file (in file-name order) and room:
//! 1. furniture counts only when its entry says `"valid": true`; a room is made
//!    only from at least 2 such children whose scales all lie within [1e-5, 5];
//! 2. rooms are deduplicated by `instanceid` over all house files (the first file
//!    wins); a room's id is `<house file stem>_<instanceid>`;
//! 3. room type: `type.lower()` contains "bed", "living" or "dining";
//! 4. filters: 3 to 13 (bedroom) or 21 objects; every valid item's category maps
//!    to a class of the room type; not in `--invalid-rooms`; no model in
//!    `--blacklist`; a bed in bedrooms; a floor within 6×6 m (bedroom) or 12×12 m;
//!    listed in `--splits` (which also gives the split); every model boxable from
//!    its `raw_model.obj`; box corners at heights within [-0.005, 4] m.
//!
//! An object is the model's local box (from `raw_model.obj`, cached per folder by
//! [`BoxCache`]) × the child's scale, turned by `yaw = 2·atan2(q_y, q_w)`, moved to
//! `pos`, and expressed relative to the centre of the bounding box of the room's
//! `Floor` meshes (x, y and z). A malformed furniture, mesh or child entry drops the
//! rooms that use it, reported with file, room and field; the rest of the house and
//! the batch go on.

use crate::future::{category_to_class, read_latent32, read_model_info, BoxCache, ModelBox};
use crate::DataError;
use hierrel_scene::{FeatureSource, FloorPlan, RoomType, Scene, SceneObject, SceneSet};
use serde_json::Value;
use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};

/// Does a 3D-FRONT room type string belong to `room`? ATISS's rule: the lower-cased
/// type contains "bed", "living" or "dining" (so `KidsRoom`, `ElderlyRoom` and
/// `NannyRoom` are no bedrooms, and `LivingDiningRoom` is both a living and a dining
/// room).
pub fn room_type_matches(room: RoomType, front_type: &str) -> bool {
    let t = front_type.to_lowercase();
    t.contains(match room {
        RoomType::Bedroom => "bed",
        RoomType::LivingRoom => "living",
        RoomType::DiningRoom => "dining",
    })
}

/// Fewest objects of a kept room (ATISS `at_least_boxes(3)`).
pub const MIN_OBJECTS: usize = 3;

/// Most objects of a kept room (ATISS `at_most_boxes`): 13 in bedrooms, 21 in living
/// and dining rooms. (The bedroom slot layout, [`RoomType::max_objects`], holds 12.)
pub fn max_objects(room: RoomType) -> usize {
    match room {
        RoomType::Bedroom => 13,
        _ => 21,
    }
}

/// Scales a valid furniture child may have, per axis (outside: the room is dropped).
pub const SCALE_RANGE: (f64, f64) = (1e-5, 5.0);

/// Heights every box corner of a kept room lies within, metres (ATISS
/// `room_larger_than_along_axis(-0.005)` and `room_smaller_than_along_axis(4.0)`).
pub const HEIGHT_RANGE: (f64, f64) = (-0.005, 4.0);

/// The 3D-FUTURE side: categories by model id, model folders, boxes (cached per
/// folder) and DiffuScene latents.
pub struct FutureLibrary {
    root: PathBuf,
    /// model id → raw category (`None`: null in `model_info.json`).
    models: HashMap<String, Option<String>>,
    boxes: BoxCache,
    memo: HashMap<String, Result<ModelBox, String>>,
    latents: HashMap<String, Option<[f32; 32]>>,
}

impl FutureLibrary {
    /// A library with no models (every valid furniture is then unmapped) and no
    /// box cache.
    pub fn empty(root: &Path) -> Self {
        Self {
            root: root.to_path_buf(),
            models: HashMap::new(),
            boxes: BoxCache::disabled(root),
            memo: HashMap::new(),
            latents: HashMap::new(),
        }
    }

    /// Opens a 3D-FUTURE folder holding `model_info.json` and one folder per model.
    /// Only `model_info.json` (and the box cache, if any) is read here; each model's
    /// `raw_model.obj` is read the first time a room needs its box.
    pub fn open(root: &Path) -> Result<Self, DataError> {
        let info = read_model_info(&root.join("model_info.json"))?;
        let models = info.into_iter().map(|m| (m.model_id, m.category)).collect();
        Ok(Self { models, boxes: BoxCache::open(root), ..Self::empty(root) })
    }

    /// The raw category of a model: `None` when `model_info.json` does not list it,
    /// `Some(None)` when its category is null.
    pub fn category(&self, jid: &str) -> Option<Option<&str>> {
        self.models.get(jid).map(|c| c.as_deref())
    }

    /// The local box of a model's `raw_model.obj`.
    pub fn bounds(&mut self, jid: &str) -> Result<ModelBox, String> {
        if let Some(r) = self.memo.get(jid) {
            return r.clone();
        }
        let r = self.boxes.bounds(jid);
        self.memo.insert(jid.to_string(), r.clone());
        r
    }

    /// The box cache (reads, hits, where it was loaded from).
    pub fn box_cache(&self) -> &BoxCache {
        &self.boxes
    }

    /// Writes the box cache if it changed; returns the file written.
    pub fn save_cache(&mut self) -> Result<Option<PathBuf>, String> {
        self.boxes.save()
    }

    fn latent(&mut self, jid: &str) -> Option<[f32; 32]> {
        let root = &self.root;
        *self.latents.entry(jid.to_string()).or_insert_with(|| read_latent32(&root.join(jid)).ok().flatten())
    }
}

/// Why a room was left out. The order is the order of the checks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum RejectKind {
    /// A furniture, mesh or child entry it uses has a field of the wrong shape.
    Malformed,
    /// A valid furniture child's scale lies outside [`SCALE_RANGE`].
    Scale,
    /// Outside [`MIN_OBJECTS`]`..=`[`max_objects`] valid furniture children.
    ObjectCount,
    /// Its `instanceid` was taken by a room of an earlier house file.
    Duplicate,
    /// A valid item's model is not in `model_info.json`, or its category is null or
    /// not a class of the room type.
    UnmappedCategory,
    /// Listed in `--invalid-rooms`.
    InvalidRoom,
    /// Uses a model listed in `--blacklist`.
    Blacklisted,
    /// A bedroom without a double, single or kids bed.
    NoBed,
    /// No `Floor` mesh with a face.
    NoFloor,
    /// The floor's bounding box exceeds the room type's limit.
    FloorSize,
    /// `--splits` was given and does not list the room.
    NotInSplit,
    /// A model's `raw_model.obj` is missing or unreadable: the object has no box.
    MissingModel,
    /// A model's box has zero extent on an axis.
    DegenerateBox,
    /// A box corner lies outside [`HEIGHT_RANGE`].
    Height,
    /// The room fails the scene checks ([`Scene::validate`]).
    Invalid,
}

impl RejectKind {
    pub const ALL: [RejectKind; 15] = [
        RejectKind::Malformed,
        RejectKind::Scale,
        RejectKind::ObjectCount,
        RejectKind::Duplicate,
        RejectKind::UnmappedCategory,
        RejectKind::InvalidRoom,
        RejectKind::Blacklisted,
        RejectKind::NoBed,
        RejectKind::NoFloor,
        RejectKind::FloorSize,
        RejectKind::NotInSplit,
        RejectKind::MissingModel,
        RejectKind::DegenerateBox,
        RejectKind::Height,
        RejectKind::Invalid,
    ];

    /// The name in reports.
    pub fn key(self) -> &'static str {
        match self {
            RejectKind::Malformed => "malformed",
            RejectKind::Scale => "scale",
            RejectKind::ObjectCount => "object_count",
            RejectKind::Duplicate => "duplicate",
            RejectKind::UnmappedCategory => "unmapped_category",
            RejectKind::InvalidRoom => "invalid_room",
            RejectKind::Blacklisted => "blacklisted",
            RejectKind::NoBed => "no_bed",
            RejectKind::NoFloor => "no_floor",
            RejectKind::FloorSize => "floor_size",
            RejectKind::NotInSplit => "not_in_split",
            RejectKind::MissingModel => "missing_model",
            RejectKind::DegenerateBox => "degenerate_box",
            RejectKind::Height => "height",
            RejectKind::Invalid => "invalid",
        }
    }
}

impl std::fmt::Display for RejectKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.key())
    }
}

/// A room left out, for the import report.
#[derive(Debug, Clone, PartialEq)]
pub struct Rejected {
    pub file: PathBuf,
    pub room: String,
    pub kind: RejectKind,
    pub reason: String,
}

/// Counters of one import.
#[derive(Debug, Default, Clone, PartialEq)]
pub struct ImportReport {
    pub files: usize,
    /// Files that could not be read as a house (and models whose OBJ failed, once each).
    pub bad_files: Vec<(PathBuf, String)>,
    /// Rooms of the wanted type met, duplicates and rejected ones included.
    pub rooms_seen: usize,
    pub rejected: Vec<Rejected>,
    /// Furniture children of wanted rooms skipped because their entry is not `"valid": true`.
    pub objects_skipped: usize,
    pub objects_without_latent: usize,
    /// Entries that no room can use (a furniture or mesh without uid, a room without
    /// type), ignored box-cache files, a cache that could not be written.
    pub warnings: Vec<String>,
    /// `raw_model.obj` files parsed, and boxes taken from the cache unchanged.
    pub models_read: usize,
    pub models_cached: usize,
    /// The box cache file in use, if any.
    pub box_cache: Option<PathBuf>,
}

impl ImportReport {
    /// Rooms rejected per reason, in the order of the checks (reasons with none left out).
    pub fn counts(&self) -> Vec<(RejectKind, usize)> {
        RejectKind::ALL.iter().map(|k| (*k, self.count(*k))).filter(|(_, n)| *n > 0).collect()
    }

    /// Rooms rejected for `kind`.
    pub fn count(&self, kind: RejectKind) -> usize {
        self.rejected.iter().filter(|r| r.kind == kind).count()
    }
}

pub use crate::splits::{parse_splits, read_splits, SplitTable};

/// Reads a list of ids, one a line (ATISS's `invalid_threed_front_rooms.txt`,
/// room `instanceid`s, and `black_list.txt`, 3D-FUTURE model ids); blank lines and
/// surrounding spaces are ignored.
pub fn read_id_list(path: &Path) -> Result<HashSet<String>, DataError> {
    let text = std::fs::read_to_string(path).map_err(|e| DataError::io(path, e))?;
    Ok(text.lines().map(str::trim).filter(|l| !l.is_empty()).map(String::from).collect())
}

/// The optional ATISS lists. Without them every room that passes the other rules is
/// kept and has no split (the CLI then draws one by `--test-fraction`).
#[derive(Debug, Clone, Default)]
pub struct ImportOptions {
    /// `--splits`: only the rooms it lists are kept, each in its split.
    pub splits: Option<SplitTable>,
    /// `--invalid-rooms`: room `instanceid`s (or full ids) to drop.
    pub invalid_rooms: Option<HashSet<String>>,
    /// `--blacklist`: model ids; a room using one is dropped.
    pub blacklist: Option<HashSet<String>>,
}

/// Imports the rooms of type `room` from one house file on its own (no other file
/// to deduplicate against, no lists).
pub fn import_scene_file(
    path: &Path,
    room: RoomType,
    lib: &mut FutureLibrary,
    report: &mut ImportReport,
) -> Result<Vec<Scene>, DataError> {
    let text = std::fs::read_to_string(path).map_err(|e| DataError::io(path, e))?;
    import_scene_text(path, &text, room, lib, report)
}

/// [`import_scene_file`] on the file's text; `path` names it in errors and gives the
/// room ids their stem.
pub fn import_scene_text(
    path: &Path,
    text: &str,
    room: RoomType,
    lib: &mut FutureLibrary,
    report: &mut ImportReport,
) -> Result<Vec<Scene>, DataError> {
    import_house(path, text, room, lib, &ImportOptions::default(), &mut HashMap::new(), report)
}

/// A JSON value, shortened for a message.
fn short(v: &Value) -> String {
    let s = v.to_string();
    if s.chars().count() > 40 {
        format!("{}...", s.chars().take(40).collect::<String>())
    } else {
        s
    }
}

/// `N` finite numbers, or what is wrong.
fn numbers<const N: usize>(v: Option<&Value>) -> Result<[f64; N], String> {
    let found = match v {
        None => "nothing".to_string(),
        Some(Value::Array(a)) if a.len() == N => {
            let mut out = [0.0; N];
            let mut ok = true;
            for (o, x) in out.iter_mut().zip(a) {
                match x.as_f64() {
                    Some(f) if f.is_finite() => *o = f,
                    _ => ok = false,
                }
            }
            if ok {
                return Ok(out);
            }
            short(&Value::Array(a.clone()))
        }
        Some(x) => short(x),
    };
    Err(format!("{N} finite numbers, found {found}"))
}

/// A valid furniture entry's model id, or why the entry is malformed.
enum Furniture<'a> {
    Valid(&'a str),
    Bad(String),
}

struct FloorMesh {
    xyz: Vec<[f64; 3]>,
    faces: Vec<[usize; 3]>,
}

enum Mesh {
    Floor(FloorMesh),
    Other,
    Bad(String),
}

fn parse_floor(i: usize, uid: &str, m: &Value) -> Mesh {
    let bad = |field: &str, expected: String| {
        Mesh::Bad(format!("field 'mesh[{i}].{field}' (uid '{uid}'): expected {expected}"))
    };
    let Some(Value::Array(xyz)) = m.get("xyz") else {
        return bad("xyz", "a flat list of x, y, z numbers".into());
    };
    let flat: Option<Vec<f64>> = xyz.iter().map(|v| v.as_f64().filter(|f| f.is_finite())).collect();
    let Some(flat) = flat.filter(|f| f.len() % 3 == 0) else {
        return bad("xyz", "a flat list of finite x, y, z triples".into());
    };
    let nv = flat.len() / 3;
    let Some(Value::Array(faces)) = m.get("faces") else {
        return bad("faces", "a flat list of vertex indices".into());
    };
    let idx: Option<Vec<usize>> =
        faces.iter().map(|v| v.as_u64().and_then(|k| usize::try_from(k).ok()).filter(|k| *k < nv)).collect();
    let Some(idx) = idx.filter(|f| f.len() % 3 == 0) else {
        return bad("faces", format!("index triples within 0..{nv}"));
    };
    Mesh::Floor(FloorMesh {
        xyz: flat.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
        faces: idx.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
    })
}

/// One valid furniture child of a room.
struct Child<'a> {
    uid: &'a str,
    jid: &'a str,
    pos: [f64; 3],
    rot: [f64; 4],
    scale: [f64; 3],
}

/// A room's children, read: its valid furniture and its floor meshes.
struct RoomParts<'a> {
    furniture: Vec<Child<'a>>,
    floors: Vec<&'a FloorMesh>,
    skipped: usize,
}

type Reject = (RejectKind, String);

/// ATISS's parse stage for one room: valid furniture children (with pos, rot and
/// scale), the scale check, the floor meshes.
fn room_parts<'a>(
    ri: usize,
    r: &'a Value,
    furniture: &HashMap<&'a str, Furniture<'a>>,
    not_valid: &HashSet<&'a str>,
    meshes: &'a HashMap<&'a str, Mesh>,
) -> Result<RoomParts<'a>, Reject> {
    let malformed = |m: String| (RejectKind::Malformed, m);
    let children: &[Value] = match r.get("children") {
        None | Some(Value::Null) => &[],
        Some(Value::Array(a)) => a,
        Some(x) => {
            return Err(malformed(format!("field 'scene.room[{ri}].children': expected a list, found {}", short(x))))
        }
    };
    let mut parts = RoomParts { furniture: Vec::new(), floors: Vec::new(), skipped: 0 };
    let mut bad_scale = None;
    for (ci, c) in children.iter().enumerate() {
        let field = |f: &str| format!("scene.room[{ri}].children[{ci}].{f}");
        let Some(reference) = c.get("ref").and_then(Value::as_str) else {
            return Err(malformed(format!(
                "field '{}': expected the uid of a furniture or mesh entry, found {}",
                field("ref"),
                c.get("ref").map_or("nothing".into(), short)
            )));
        };
        if let Some(f) = furniture.get(reference) {
            let jid = match f {
                Furniture::Valid(j) => *j,
                Furniture::Bad(m) => return Err(malformed(m.clone())),
            };
            let pos =
                numbers::<3>(c.get("pos")).map_err(|e| malformed(format!("field '{}': expected {e}", field("pos"))))?;
            let rot =
                numbers::<4>(c.get("rot")).map_err(|e| malformed(format!("field '{}': expected {e}", field("rot"))))?;
            let scale = numbers::<3>(c.get("scale"))
                .map_err(|e| malformed(format!("field '{}': expected {e}", field("scale"))))?;
            if rot.iter().map(|v| v * v).sum::<f64>().sqrt() < 1e-6 {
                return Err(malformed(format!(
                    "field '{}': {rot:?} is no rotation (expected a unit quaternion x, y, z, w)",
                    field("rot")
                )));
            }
            if bad_scale.is_none() && scale.iter().any(|s| !(SCALE_RANGE.0..=SCALE_RANGE.1).contains(s)) {
                bad_scale = Some(format!(
                    "furniture '{reference}' ({jid}): scale {scale:?} outside [{}, {}]",
                    SCALE_RANGE.0, SCALE_RANGE.1
                ));
            }
            parts.furniture.push(Child { uid: reference, jid, pos, rot, scale });
        } else if let Some(m) = meshes.get(reference) {
            match m {
                Mesh::Floor(f) => parts.floors.push(f),
                Mesh::Other => {}
                Mesh::Bad(e) => return Err(malformed(e.clone())),
            }
        } else if not_valid.contains(reference) {
            parts.skipped += 1;
        }
    }
    if let Some(e) = bad_scale {
        return Err((RejectKind::Scale, e));
    }
    Ok(parts)
}

/// A list field of a house (absent or null: empty).
fn json_list<'a>(path: &Path, v: Option<&'a Value>, field: &str) -> Result<&'a [Value], DataError> {
    match v {
        None | Some(Value::Null) => Ok(&[]),
        Some(Value::Array(a)) => Ok(a),
        Some(x) => Err(DataError::field(path, field, &format!("a list, found {}", short(x)))),
    }
}

/// Imports one house file: every room is read (rooms of other types still take
/// their `instanceid` in `seen`), the rooms of type `room` are filtered and built.
fn import_house(
    path: &Path,
    text: &str,
    room: RoomType,
    lib: &mut FutureLibrary,
    opts: &ImportOptions,
    seen: &mut HashMap<String, PathBuf>,
    report: &mut ImportReport,
) -> Result<Vec<Scene>, DataError> {
    let doc: Value = serde_json::from_str(text)
        .map_err(|e| DataError::field(path, "(json)", &format!("a 3D-FRONT house in JSON ({e})")))?;
    let Value::Object(top) = &doc else {
        return Err(DataError::field(path, "(top level)", "a JSON object (a 3D-FRONT house)"));
    };
    let furniture_list = json_list(path, top.get("furniture"), "furniture")?;
    let mesh_list = json_list(path, top.get("mesh"), "mesh")?;
    let Some(tree @ Value::Object(_)) = top.get("scene") else {
        return Err(DataError::field(path, "scene", "an object holding the room list"));
    };
    let rooms = json_list(path, tree.get("room"), "scene.room")?;

    // Furniture by uid: ATISS keeps only entries with "valid": true.
    let mut furniture: HashMap<&str, Furniture> = HashMap::new();
    let mut not_valid: HashSet<&str> = HashSet::new();
    for (i, f) in furniture_list.iter().enumerate() {
        let Some(uid) = f.get("uid").and_then(Value::as_str) else {
            report
                .warnings
                .push(format!("{}: field 'furniture[{i}].uid': expected a string; entry left out", path.display()));
            continue;
        };
        match f.get("valid") {
            Some(Value::Bool(true)) => {}
            None | Some(Value::Null) | Some(Value::Bool(false)) => {
                not_valid.insert(uid);
                continue;
            }
            Some(x) => {
                furniture.insert(
                    uid,
                    Furniture::Bad(format!(
                        "field 'furniture[{i}].valid' (uid '{uid}'): expected true or false, found {}",
                        short(x)
                    )),
                );
                continue;
            }
        }
        let entry = match f.get("jid").and_then(Value::as_str).filter(|j| !j.is_empty()) {
            Some(j) => Furniture::Valid(j),
            None => Furniture::Bad(format!(
                "field 'furniture[{i}].jid' (uid '{uid}'): expected a 3D-FUTURE model id, found {}",
                f.get("jid").map_or("nothing".into(), short)
            )),
        };
        furniture.insert(uid, entry);
    }
    let mut meshes: HashMap<&str, Mesh> = HashMap::new();
    for (i, m) in mesh_list.iter().enumerate() {
        let Some(uid) = m.get("uid").and_then(Value::as_str) else {
            report
                .warnings
                .push(format!("{}: field 'mesh[{i}].uid': expected a string; entry left out", path.display()));
            continue;
        };
        let mesh = match m.get("type") {
            Some(Value::String(t)) if t == "Floor" => parse_floor(i, uid, m),
            Some(Value::String(_)) => Mesh::Other,
            x => Mesh::Bad(format!(
                "field 'mesh[{i}].type' (uid '{uid}'): expected a string such as \"Floor\", found {}",
                x.map_or("nothing".into(), short)
            )),
        };
        meshes.insert(uid, mesh);
    }

    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    // ATISS's json_path: the file name up to its first dot.
    let stem = name.split('.').next().filter(|s| !s.is_empty()).unwrap_or(&name).to_string();
    let mut out = Vec::new();
    for (ri, r) in rooms.iter().enumerate() {
        let Some(kind) = r.get("type").and_then(Value::as_str) else {
            report.warnings.push(format!(
                "{}: field 'scene.room[{ri}].type': expected a room type string; room left out",
                path.display()
            ));
            continue;
        };
        let wanted = room_type_matches(room, kind);
        let inst = r.get("instanceid").and_then(Value::as_str).filter(|s| !s.is_empty());
        let id = match inst {
            Some(i) => format!("{stem}_{i}"),
            None => format!("{stem}_scene.room[{ri}]"),
        };
        if wanted {
            report.rooms_seen += 1;
        }
        let outcome = (|| {
            let Some(inst) = inst else {
                return Err((
                    RejectKind::Malformed,
                    format!("field 'scene.room[{ri}].instanceid': expected a non-empty string"),
                ));
            };
            let parts = room_parts(ri, r, &furniture, &not_valid, &meshes)?;
            if wanted {
                report.objects_skipped += parts.skipped;
            }
            if parts.furniture.len() < 2 {
                return Err((
                    RejectKind::ObjectCount,
                    format!("{} objects, outside {MIN_OBJECTS}..={}", parts.furniture.len(), max_objects(room)),
                ));
            }
            if let Some(first) = seen.get(inst) {
                return Err((
                    RejectKind::Duplicate,
                    format!("instanceid '{inst}' was already read from {}", first.display()),
                ));
            }
            seen.insert(inst.to_string(), path.to_path_buf());
            if !wanted {
                return Ok(None);
            }
            build_room(&id, inst, &parts, room, lib, opts, report).map(Some)
        })();
        match outcome {
            Ok(Some(s)) => out.push(s),
            Ok(None) => {}
            Err((kind, reason)) if wanted => {
                report.rejected.push(Rejected { file: path.to_path_buf(), room: id, kind, reason })
            }
            Err(_) => {}
        }
    }
    Ok(out)
}

/// ATISS's filter chain on a room made by the parse stage, then its boxes.
#[allow(clippy::too_many_arguments)]
fn build_room(
    id: &str,
    inst: &str,
    parts: &RoomParts,
    room: RoomType,
    lib: &mut FutureLibrary,
    opts: &ImportOptions,
    report: &mut ImportReport,
) -> Result<Scene, Reject> {
    let n = parts.furniture.len();
    if !(MIN_OBJECTS..=max_objects(room)).contains(&n) {
        return Err((RejectKind::ObjectCount, format!("{n} objects, outside {MIN_OBJECTS}..={}", max_objects(room))));
    }
    let mut classes = Vec::with_capacity(n);
    for f in &parts.furniture {
        let class = match lib.category(f.jid) {
            None => Err(format!("furniture '{}' is model '{}', which model_info.json does not list", f.uid, f.jid)),
            Some(None) => Err(format!("furniture '{}' (model '{}') has a null category", f.uid, f.jid)),
            Some(Some(cat)) => category_to_class(room, cat)
                .ok_or_else(|| format!("furniture '{}' (model '{}') is a '{cat}', no {room} class", f.uid, f.jid)),
        };
        classes.push(class.map_err(|e| (RejectKind::UnmappedCategory, e))?);
    }
    if opts.invalid_rooms.as_ref().is_some_and(|l| l.contains(inst) || l.contains(id)) {
        return Err((RejectKind::InvalidRoom, format!("'{inst}' is listed as an invalid room")));
    }
    if let Some(f) = opts.blacklist.as_ref().and_then(|l| parts.furniture.iter().find(|f| l.contains(f.jid))) {
        return Err((
            RejectKind::Blacklisted,
            format!("furniture '{}' is model '{}', which is blacklisted", f.uid, f.jid),
        ));
    }
    if room == RoomType::Bedroom && !classes.iter().any(|c| matches!(*c, "double_bed" | "single_bed" | "kids_bed")) {
        return Err((RejectKind::NoBed, "no bed".into()));
    }
    // The floor: every vertex of the room's Floor meshes (ATISS's floor_plan_bbox).
    if parts.floors.iter().all(|f| f.faces.is_empty()) {
        return Err((RejectKind::NoFloor, "no Floor mesh".into()));
    }
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for v in parts.floors.iter().flat_map(|f| &f.xyz) {
        for k in 0..3 {
            lo[k] = lo[k].min(v[k]);
            hi[k] = hi[k].max(v[k]);
        }
    }
    let lim = room.max_floor_extent();
    let (ex, ez) = (hi[0] - lo[0], hi[2] - lo[2]);
    if ex > lim || ez > lim {
        return Err((RejectKind::FloorSize, format!("floor {ex:.2} x {ez:.2} m exceeds the {lim} x {lim} m limit")));
    }
    let center = [0, 1, 2].map(|k| (lo[k] + hi[k]) * 0.5);
    let split = match &opts.splits {
        Some(t) => Some(t.get(inst, id).ok_or((RejectKind::NotInSplit, format!("'{inst}' is not in the split file")))?),
        None => None,
    };
    let mut objects = Vec::with_capacity(n);
    let (mut y_lo, mut y_hi) = (f64::INFINITY, f64::NEG_INFINITY);
    let mut missing_latent = 0;
    for (c, class) in parts.furniture.iter().zip(&classes) {
        let (bmin, bmax) = lib.bounds(c.jid).map_err(|e| {
            // One report per broken model file, however many objects use it.
            let file = lib.root.join(c.jid);
            if !report.bad_files.iter().any(|(f, _)| *f == file) {
                report.bad_files.push((file, e.clone()));
            }
            (RejectKind::MissingModel, format!("furniture '{}' (model '{}') has no box: {e}", c.uid, c.jid))
        })?;
        let (pos, rot, scale) = (c.pos, c.rot, c.scale);
        let half = [0, 1, 2].map(|k| (bmax[k] - bmin[k]) * 0.5 * scale[k]);
        if half.iter().any(|h| *h <= 0.0) {
            return Err((RejectKind::DegenerateBox, format!("furniture '{}' ({}) has a zero-size box", c.uid, c.jid)));
        }
        let local_c = [0, 1, 2].map(|k| (bmax[k] + bmin[k]) * 0.5 * scale[k]);
        let yaw = hierrel_scene::geometry::wrap_angle(2.0 * rot[1].atan2(rot[3]));
        let (s, co) = yaw.sin_cos();
        let world =
            [pos[0] + co * local_c[0] + s * local_c[2], pos[1] + local_c[1], pos[2] - s * local_c[0] + co * local_c[2]];
        y_lo = y_lo.min(world[1] - half[1]);
        y_hi = y_hi.max(world[1] + half[1]);
        let feature = lib.latent(c.jid);
        if feature.is_none() {
            missing_latent += 1;
        }
        objects.push(SceneObject {
            class: class.to_string(),
            size: half.map(|h| h as f32),
            position: [0, 1, 2].map(|k| (world[k] - center[k]) as f32),
            yaw: yaw as f32,
            feature: feature.unwrap_or([0.0; 32]),
            model_id: Some(c.jid.to_string()),
        });
    }
    if y_lo < HEIGHT_RANGE.0 || y_hi > HEIGHT_RANGE.1 {
        return Err((
            RejectKind::Height,
            format!("box corners at heights {y_lo:.3}..{y_hi:.3} m, outside {}..{} m", HEIGHT_RANGE.0, HEIGHT_RANGE.1),
        ));
    }
    let polygons = parts
        .floors
        .iter()
        .flat_map(|f| {
            f.faces
                .iter()
                .map(|t| t.map(|i| [(f.xyz[i][0] - center[0]) as f32, (f.xyz[i][2] - center[2]) as f32]).to_vec())
        })
        .collect();
    let scene = Scene {
        id: id.to_string(),
        room_type: room,
        floor: FloorPlan { polygons },
        doors: vec![],
        ceiling_height: hierrel_scene::DEFAULT_CEILING_M,
        objects,
        feature_source: if missing_latent == 0 { FeatureSource::DiffusceneLatent } else { FeatureSource::Zero },
        split,
    };
    scene.validate().map_err(|e| (RejectKind::Invalid, format!("field '{}': expected {}", e.field, e.expected)))?;
    report.objects_without_latent += missing_latent;
    Ok(scene)
}

/// Imports every `*.json` house file under `scenes_dir` (ATISS's rules, no lists).
pub fn import(scenes_dir: &Path, future_dir: &Path, room: RoomType) -> Result<(SceneSet, ImportReport), DataError> {
    import_with(scenes_dir, future_dir, room, &ImportOptions::default())
}

/// Imports every `*.json` house file under `scenes_dir`, in file-name order, with the
/// lists of `opts`. Bad files and rejected rooms are reported; the good rooms are
/// kept. The 3D-FUTURE box cache is written back when it changed.
pub fn import_with(
    scenes_dir: &Path,
    future_dir: &Path,
    room: RoomType,
    opts: &ImportOptions,
) -> Result<(SceneSet, ImportReport), DataError> {
    let mut lib = FutureLibrary::open(future_dir)?;
    let mut files: Vec<(String, PathBuf)> = std::fs::read_dir(scenes_dir)
        .map_err(|e| DataError::io(scenes_dir, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "json"))
        .map(|p| (p.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default(), p))
        .collect();
    files.sort();
    let mut report = ImportReport::default();
    let mut seen = HashMap::new();
    let mut scenes = Vec::new();
    for (_, f) in &files {
        report.files += 1;
        let r = std::fs::read_to_string(f)
            .map_err(|e| DataError::io(f, e))
            .and_then(|text| import_house(f, &text, room, &mut lib, opts, &mut seen, &mut report));
        match r {
            Ok(s) => scenes.extend(s),
            Err(e) => report.bad_files.push((f.clone(), e.to_string())),
        }
    }
    for (p, why) in &lib.box_cache().ignored {
        report.warnings.push(format!("{}: box cache ignored ({why}); rebuilt", p.display()));
    }
    report.models_read = lib.box_cache().reads;
    report.models_cached = lib.box_cache().hits;
    report.box_cache = match lib.save_cache() {
        Ok(Some(p)) => Some(p),
        Ok(None) => lib.box_cache().loaded_from.clone(),
        Err(e) => {
            report.warnings.push(e);
            None
        }
    };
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
