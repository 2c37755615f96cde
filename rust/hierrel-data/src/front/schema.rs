//! Reading a 3D-FRONT house JSON: its `furniture` and `mesh` tables (indexed by
//! uid) and ATISS's parse stage per room (valid furniture children, the scale check,
//! the floor meshes). Malformed entries become messages naming the field, so only
//! the rooms that use them are dropped.

use super::{Reject, RejectKind, SCALE_RANGE};
use crate::DataError;
use serde_json::Value;
use std::collections::{HashMap, HashSet};
use std::path::Path;

/// A JSON value, shortened for a message.
pub(super) fn short(v: &Value) -> String {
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
pub(super) enum Furniture<'a> {
    /// `"valid": true` with this 3D-FUTURE model id (`jid`).
    Valid(&'a str),
    /// The message naming the malformed field.
    Bad(String),
}

/// Indexes a house's `furniture` list by uid: entries with `"valid": true` (ATISS
/// keeps only those) in the map, the uids of entries that are not valid in the set.
/// An entry without a string uid can be used by no room: it is left out with a
/// warning.
pub(super) fn index_furniture<'a>(
    path: &Path,
    list: &'a [Value],
    warnings: &mut Vec<String>,
) -> (HashMap<&'a str, Furniture<'a>>, HashSet<&'a str>) {
    let mut furniture: HashMap<&str, Furniture> = HashMap::new();
    let mut not_valid: HashSet<&str> = HashSet::new();
    for (i, f) in list.iter().enumerate() {
        let Some(uid) = f.get("uid").and_then(Value::as_str) else {
            warnings.push(format!("{}: field 'furniture[{i}].uid': expected a string; entry left out", path.display()));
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
    (furniture, not_valid)
}

/// The triangles of a `Floor` mesh, in 3D-FRONT's frame (metres, y up).
pub(super) struct FloorMesh {
    /// Vertex positions (x, y, z).
    pub(super) xyz: Vec<[f64; 3]>,
    /// Vertex-index triples into `xyz`.
    pub(super) faces: Vec<[usize; 3]>,
}

/// A `mesh` entry as far as the importer cares.
pub(super) enum Mesh {
    /// A `Floor` mesh.
    Floor(FloorMesh),
    /// Any other mesh type (walls, ceilings, ...): ignored.
    Other,
    /// The message naming the malformed field.
    Bad(String),
}

/// Indexes a house's `mesh` list by uid. An entry without a string uid is left out
/// with a warning.
pub(super) fn index_meshes<'a>(path: &Path, list: &'a [Value], warnings: &mut Vec<String>) -> HashMap<&'a str, Mesh> {
    let mut meshes: HashMap<&str, Mesh> = HashMap::new();
    for (i, m) in list.iter().enumerate() {
        let Some(uid) = m.get("uid").and_then(Value::as_str) else {
            warnings.push(format!("{}: field 'mesh[{i}].uid': expected a string; entry left out", path.display()));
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
    meshes
}

/// Reads `mesh[i]` (uid `uid`) as a floor: flat `xyz` (x, y, z triples) and
/// `faces` (vertex-index triples) lists; anything else is [`Mesh::Bad`].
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
pub(super) struct Child<'a> {
    /// The furniture entry's uid (the child's `ref`).
    pub(super) uid: &'a str,
    /// The 3D-FUTURE model id.
    pub(super) jid: &'a str,
    /// Position, metres.
    pub(super) pos: [f64; 3],
    /// Rotation quaternion (x, y, z, w).
    pub(super) rot: [f64; 4],
    /// Scale per axis.
    pub(super) scale: [f64; 3],
}

/// A room's children, read: its valid furniture and its floor meshes.
pub(super) struct RoomParts<'a> {
    /// The valid furniture children, in child order.
    pub(super) furniture: Vec<Child<'a>>,
    /// The `Floor` meshes it references.
    pub(super) floors: Vec<&'a FloorMesh>,
    /// Children whose furniture entry is not `"valid": true`.
    pub(super) skipped: usize,
}

/// ATISS's parse stage for one room: valid furniture children (with pos, rot and
/// scale), the scale check, the floor meshes.
pub(super) fn room_parts<'a>(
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
pub(super) fn json_list<'a>(path: &Path, v: Option<&'a Value>, field: &str) -> Result<&'a [Value], DataError> {
    match v {
        None | Some(Value::Null) => Ok(&[]),
        Some(Value::Array(a)) => Ok(a),
        Some(x) => Err(DataError::field(path, field, &format!("a list, found {}", short(x)))),
    }
}
