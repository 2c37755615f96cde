//! How rooms are named in the ATISS layout: folder names (`scene_uid`), split-CSV
//! keys (`scene_id`) and `json_path`, and their inverse (see the module docs of
//! [`crate::atiss`]).

use super::OWN_PREFIX;
use hierrel_scene::Split;
use std::collections::HashMap;

/// Longest folder name written, bytes (the usual file-name limit).
pub const MAX_FOLDER_NAME: usize = 255;

/// How one room is named in the ATISS layout: its folder is
/// `<json_path>_<scene_id>` (= `scene_uid`) and its split-CSV key is `scene_id`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct AtissName {
    /// The house file's stem for a 3D-FRONT-form id, else [`OWN_PREFIX`].
    pub json_path: String,
    /// The room's instance id, or its escaped id ([`escape_key`]); never holds `_`.
    pub scene_id: String,
}

impl AtissName {
    /// `<json_path>_<scene_id>`: ATISS's `scene_uid` and the room's folder name.
    pub fn scene_uid(&self) -> String {
        format!("{}_{}", self.json_path, self.scene_id)
    }
}

fn key_char(b: u8) -> bool {
    b.is_ascii_alphanumeric() || b == b'-'
}

/// The id with every byte outside `[A-Za-z0-9-]` written `%XX` (so no `_`, `.` or
/// path separator is left); [`unescape_key`] inverts it.
pub fn escape_key(id: &str) -> String {
    let mut out = String::with_capacity(id.len());
    for b in id.bytes() {
        if key_char(b) {
            out.push(b as char);
        } else {
            out.push_str(&format!("%{b:02X}"));
        }
    }
    out
}

/// Inverse of [`escape_key`]; `None` for text it cannot have written.
pub fn unescape_key(key: &str) -> Option<String> {
    let b = key.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' {
            let hex = std::str::from_utf8(b.get(i + 1..i + 3)?).ok()?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else if key_char(b[i]) {
            out.push(b[i]);
            i += 1;
        } else {
            return None;
        }
    }
    String::from_utf8(out).ok()
}

/// `(stem, instanceid)` when `id` has 3D-FRONT's form: one `_` between two
/// non-empty parts of `[A-Za-z0-9-]`, the stem not [`OWN_PREFIX`].
fn front_parts(id: &str) -> Option<(&str, &str)> {
    let (a, b) = id.split_once('_')?;
    let ok = |s: &str| !s.is_empty() && s.bytes().all(key_char);
    (ok(a) && ok(b) && a != OWN_PREFIX).then_some((a, b))
}

/// The ATISS names of a set's rooms (see the module docs): 3D-FRONT-form ids keep
/// their stem and instance id unless another room has the same key; every key is
/// unique, every folder name too (ignoring letter case) and fits
/// [`MAX_FOLDER_NAME`]. Else the message says which rooms clash.
pub fn atiss_names<'a>(ids: impl IntoIterator<Item = &'a str>) -> Result<Vec<AtissName>, String> {
    let ids: Vec<&str> = ids.into_iter().collect();
    let escaped: Vec<String> = ids.iter().map(|i| escape_key(i)).collect();
    let front: Vec<Option<(&str, &str)>> = ids.iter().map(|i| front_parts(i)).collect();
    let mut uses: HashMap<&str, usize> = HashMap::new();
    for (f, e) in front.iter().zip(&escaped) {
        *uses.entry(f.map_or(e.as_str(), |(_, b)| b)).or_default() += 1;
    }
    let mut seen: HashMap<String, usize> = HashMap::new();
    let mut out = Vec::with_capacity(ids.len());
    for (i, (f, e)) in front.iter().zip(&escaped).enumerate() {
        let name = match f {
            Some((a, b)) if uses[b] == 1 => AtissName { json_path: a.to_string(), scene_id: b.to_string() },
            _ => AtissName { json_path: OWN_PREFIX.into(), scene_id: e.clone() },
        };
        let folder = name.scene_uid();
        if folder.len() > MAX_FOLDER_NAME {
            return Err(format!(
                "room {i} ('{}'): its folder name would be {} bytes, over {MAX_FOLDER_NAME}: use a shorter id",
                ids[i],
                folder.len()
            ));
        }
        if let Some(j) = seen.insert(folder.to_ascii_lowercase(), i) {
            return Err(if ids[i] == ids[j] {
                format!("rooms {j} and {i} have the same id '{}': each room needs an id of its own", ids[i])
            } else {
                format!(
                    "rooms {j} ('{}') and {i} ('{}') would be written to one folder (ids that differ only in letter case): rename one",
                    ids[j], ids[i]
                )
            });
        }
        out.push(name);
    }
    Ok(out)
}

/// The room id that an exported room's names stand for (the inverse of
/// [`atiss_names`]); a real ATISS room gives its `scene_uid`.
pub fn id_from_names(json_path: Option<&str>, scene_id: Option<&str>, scene_uid: Option<&str>) -> Option<String> {
    if json_path == Some(OWN_PREFIX) {
        if let Some(id) = scene_id.and_then(unescape_key) {
            return Some(id);
        }
    }
    scene_uid.or(scene_id).map(str::to_string)
}

/// The CSV name of a room's split (a room without one is a training room).
pub(super) fn split_name(s: Option<Split>) -> &'static str {
    crate::splits::split_name(s.unwrap_or(Split::Train))
}
