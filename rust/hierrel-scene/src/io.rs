//! Versioned JSON files for scenes and scene sets, and atomic writes.
//!
//! A scene file is the [`Scene`] object with two more keys, `"format":
//! "hierrel.scene"` and `"version": 1`; a scene-set file is the [`SceneSet`] with
//! `"format": "hierrel.scene_set"`. Every error names the file, and where it can
//! the room and the field.

use crate::scene::{FieldError, Scene, SceneSet, FORMAT_VERSION};
use serde::de::DeserializeOwned;
use serde_json::Value;
use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Value of the `format` key of a single-scene file; [`scene_from_json`] refuses any
/// other.
pub const SCENE_FORMAT: &str = "hierrel.scene";
/// Value of the `format` key of a scene-set file; [`load_scenes`] tells the two kinds
/// of file apart by it.
pub const SCENE_SET_FORMAT: &str = "hierrel.scene_set";
/// File name of the scene set inside a data-set folder.
pub const SCENE_SET_FILE: &str = "scenes.json";
/// The settle step's report beside generated rooms (`hierrel generate`); not a scene
/// file, so folder loading skips it.
pub const SETTLE_REPORT_FILE: &str = "settle.json";

/// Why a scene or scene-set file (or an output folder) could not be read or written.
/// Every variant holds the file or folder in `path`, and its message starts with it.
#[derive(Debug, thiserror::Error)]
pub enum IoError {
    /// The system refused to read, create, write or rename a file or folder.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or folder the operation was on.
        path: PathBuf,
        /// The system's error.
        source: std::io::Error,
    },
    /// The text is not JSON, not a JSON object, or not UTF-8.
    #[error("{}: not valid JSON: {msg}", path.display())]
    Syntax {
        /// The file being parsed.
        path: PathBuf,
        /// The parser's message (with line and column where it has them).
        msg: String,
    },
    /// A field is missing or has the wrong type or value, or a set's room repeats
    /// another's id or is of another room type.
    #[error("{}: field '{field}': {msg}", path.display())]
    Field {
        /// The file.
        path: PathBuf,
        /// Path of the field at fault, e.g. `objects[0].yaw` or `scenes[2].id`.
        field: String,
        /// What is wrong with it.
        msg: String,
    },
    /// The `format` key is missing or names another kind of file.
    #[error("{}: field 'format': expected {expected}, found {found}", path.display())]
    Format {
        /// The file.
        path: PathBuf,
        /// The format the reader wanted ([`SCENE_FORMAT`] or [`SCENE_SET_FORMAT`]).
        expected: String,
        /// The file's `format` value as JSON text (a string keeps its quotes), or
        /// `nothing` when the key is absent.
        found: String,
    },
    /// The `version` key is missing or is not [`FORMAT_VERSION`].
    #[error("{}: field 'version': this hierrel reads version {FORMAT_VERSION}, the file has {found}", path.display())]
    Version {
        /// The file.
        path: PathBuf,
        /// The file's `version` value as JSON text, or `no version` when absent.
        found: String,
    },
    /// A room read (or about to be written) fails [`Scene::validate`].
    #[error("{}: {source}", path.display())]
    Invalid {
        /// The file.
        path: PathBuf,
        /// The room, field and expectation at fault.
        source: FieldError,
    },
    /// An output folder is held by another command's [`FolderLock`], or a stale lock
    /// could not be taken over.
    #[error("{}: {msg}", path.display())]
    Busy {
        /// The locked folder.
        path: PathBuf,
        /// Who holds it and what to do.
        msg: String,
    },
}

/// The lock file [`FolderLock`] keeps in an output folder while a command writes it.
pub const LOCK_FILE: &str = ".hierrel.lock";

/// A command's hold on its output folder: the lock file [`LOCK_FILE`], created
/// exclusively and removed when the lock is dropped, so a second command writing the
/// same folder fails at once instead of replacing the first one's files. A lock left
/// by a process that no longer runs (killed) is taken over where the system shows
/// processes (`/proc`); elsewhere the message says to remove it.
#[derive(Debug)]
pub struct FolderLock {
    path: PathBuf,
}

impl FolderLock {
    /// Locks `dir` (created if missing) for `what` (the command, for the message).
    pub fn acquire(dir: &Path, what: &str) -> Result<Self, IoError> {
        fs::create_dir_all(dir).map_err(io_err(dir))?;
        let path = dir.join(LOCK_FILE);
        for _ in 0..2 {
            match fs::OpenOptions::new().write(true).create_new(true).open(&path) {
                Ok(mut f) => {
                    let _ = write!(f, "{} {what}", std::process::id());
                    return Ok(Self { path });
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                    let text = fs::read_to_string(&path).unwrap_or_default();
                    let pid = text.split_whitespace().next().and_then(|p| p.parse::<u32>().ok());
                    let procfs = Path::new("/proc/self").exists();
                    let gone = procfs && pid.is_some_and(|p| !Path::new(&format!("/proc/{p}")).exists());
                    if gone {
                        let _ = fs::remove_file(&path);
                        continue;
                    }
                    return Err(IoError::Busy {
                        path: dir.to_path_buf(),
                        msg: format!(
                            "another hierrel command is writing this folder ({} holds '{}'): wait for it or choose another output folder; if no such command runs, delete {}",
                            LOCK_FILE,
                            text.trim(),
                            path.display()
                        ),
                    });
                }
                Err(e) => return Err(IoError::Io { path, source: e }),
            }
        }
        Err(IoError::Busy {
            path: dir.to_path_buf(),
            msg: format!("could not take over the stale lock {}", path.display()),
        })
    }
}

impl Drop for FolderLock {
    fn drop(&mut self) {
        let _ = fs::remove_file(&self.path);
    }
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> IoError + '_ {
    move |source| IoError::Io { path: path.to_path_buf(), source }
}

/// FNV-1a, 64 bits: stable across platforms and Rust versions.
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= *b as u64;
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

/// Longest file stem [`file_stem`] returns before it shortens (file systems allow 255
/// bytes a name; this leaves room for an extension and a temporary-file prefix).
pub const MAX_STEM: usize = 160;

/// A room id as a file name stem that stays inside its folder on every system:
/// ASCII letters, digits, `-` and `_` are kept; every other byte of the id (`/`, `.`,
/// `\`, `:`, `%`, spaces, non-ASCII) is written `%XX` (its UTF-8 bytes in hex), so two
/// different ids never share a stem; an empty id is `%`; a stem that is a Windows
/// device name (`CON`, `nul`, `COM1`, ...) has its first letter encoded; a stem longer
/// than [`MAX_STEM`] keeps its start and ends in `~` and the id's 64-bit hash
/// ([`fnv1a64`]). The Blender add-on's `file_stem` (blender_addon/names.py) is the
/// same rule; a test holds them equal.
pub fn file_stem(id: &str) -> String {
    if id.is_empty() {
        return "%".into();
    }
    let mut out = String::with_capacity(id.len());
    for b in id.bytes() {
        if b.is_ascii_alphanumeric() || b == b'-' || b == b'_' {
            out.push(b as char);
        } else {
            out.push_str(&format!("%{b:02X}"));
        }
    }
    let upper = out.to_ascii_uppercase();
    let device = matches!(upper.as_str(), "CON" | "PRN" | "AUX" | "NUL")
        || ((upper.starts_with("COM") || upper.starts_with("LPT"))
            && upper.len() == 4
            && upper.as_bytes()[3].is_ascii_digit());
    if device {
        out = format!("%{:02X}{}", out.as_bytes()[0], &out[1..]);
    }
    if out.len() > MAX_STEM {
        let keep = MAX_STEM - 17;
        let mut cut = keep;
        while out.as_bytes()[cut - 1] == b'%' || (cut >= 2 && out.as_bytes()[cut - 2] == b'%') {
            cut -= 1;
        }
        out = format!("{}~{:016x}", &out[..cut], fnv1a64(id.as_bytes()));
    }
    out
}

/// The [`file_stem`]s of `ids`, or an error naming the two positions and ids whose
/// files would be one file: the same id twice, or stems that differ only in letter
/// case (one file on Windows and macOS).
pub fn file_stems<'a>(ids: impl IntoIterator<Item = &'a str>) -> Result<Vec<String>, String> {
    let mut seen: std::collections::HashMap<String, (usize, &'a str)> = std::collections::HashMap::new();
    let mut out = Vec::new();
    for (i, id) in ids.into_iter().enumerate() {
        let stem = file_stem(id);
        if let Some((j, other)) = seen.insert(stem.to_ascii_lowercase(), (i, id)) {
            return Err(if other == id {
                format!("rooms {j} and {i} have the same id '{id}': each room needs an id of its own")
            } else {
                format!(
                    "rooms {j} ('{other}') and {i} ('{id}') would be written to one file (ids that differ only in letter case): rename one"
                )
            });
        }
        out.push(stem);
    }
    Ok(out)
}

/// Writes `bytes` to `path` atomically: a temporary file in the same folder, synced,
/// then renamed over the target, so readers never see a partial file.
pub fn atomic_write(path: &Path, bytes: &[u8]) -> Result<(), IoError> {
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    fs::create_dir_all(dir).map_err(io_err(dir))?;
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let tmp = dir.join(format!(".{name}.tmp-{}", std::process::id()));
    let result = (|| {
        let mut f = fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result.map_err(io_err(path))
}

#[derive(serde::Serialize)]
struct Envelope<'a, T> {
    format: &'a str,
    version: u32,
    #[serde(flatten)]
    inner: &'a T,
}

fn with_envelope<'a, T: serde::Serialize>(inner: &'a T, format: &'a str) -> Envelope<'a, T> {
    Envelope { format, version: FORMAT_VERSION, inner }
}

/// Serialises a scene to its JSON file text.
pub fn scene_to_json(scene: &Scene) -> String {
    serde_json::to_string_pretty(&with_envelope(scene, SCENE_FORMAT)).unwrap_or_default()
}

/// Writes `scene` to `path` as a scene file ([`scene_to_json`]), atomically
/// ([`atomic_write`]). A room that fails [`Scene::validate`] is refused
/// ([`IoError::Invalid`]) and nothing is written.
pub fn save_scene(path: &Path, scene: &Scene) -> Result<(), IoError> {
    // Only rooms that read back: no number out of range leaves the engine.
    scene.validate().map_err(|source| IoError::Invalid { path: path.into(), source })?;
    atomic_write(path, scene_to_json(scene).as_bytes())
}

/// Writes `set` to `path` as a compact scene-set file, atomically ([`atomic_write`]),
/// once every room validates and no two rooms share an id; otherwise nothing is
/// written. (That every room is of the set's room type is checked on reading only.)
pub fn save_scene_set(path: &Path, set: &SceneSet) -> Result<(), IoError> {
    unique_ids(path, &set.scenes)?;
    for s in &set.scenes {
        s.validate().map_err(|source| IoError::Invalid { path: path.into(), source })?;
    }
    let text = serde_json::to_string(&with_envelope(set, SCENE_SET_FORMAT)).unwrap_or_default();
    atomic_write(path, text.as_bytes())
}

/// Parses JSON text; `path` only names the source in errors.
fn parse_value(path: &Path, text: &str) -> Result<Value, IoError> {
    serde_json::from_str(text).map_err(|e| IoError::Syntax { path: path.into(), msg: e.to_string() })
}

fn check_envelope(path: &Path, v: &mut Value, expected: &str) -> Result<(), IoError> {
    let Value::Object(map) = v else {
        return Err(IoError::Syntax { path: path.into(), msg: "expected a JSON object".into() });
    };
    let found = map.remove("format").map(|f| f.to_string()).unwrap_or_else(|| "nothing".into());
    if found.trim_matches('"') != expected {
        return Err(IoError::Format { path: path.into(), expected: expected.into(), found });
    }
    match map.remove("version") {
        Some(Value::Number(n)) if n.as_u64() == Some(FORMAT_VERSION as u64) => Ok(()),
        other => Err(IoError::Version {
            path: path.into(),
            found: other.map(|o| o.to_string()).unwrap_or_else(|| "no version".into()),
        }),
    }
}

fn from_value<T: DeserializeOwned>(path: &Path, v: Value) -> Result<T, IoError> {
    serde_path_to_error::deserialize(v).map_err(|e| IoError::Field {
        path: path.into(),
        field: e.path().to_string(),
        msg: e.into_inner().to_string(),
    })
}

/// Parses and validates a scene file's text.
pub fn scene_from_json(path: &Path, text: &str) -> Result<Scene, IoError> {
    scene_from_value(path, parse_value(path, text)?)
}

/// [`scene_from_json`] for a scene already parsed as JSON (a `hierrel serve` message).
pub fn scene_from_value(path: &Path, mut v: Value) -> Result<Scene, IoError> {
    check_envelope(path, &mut v, SCENE_FORMAT)?;
    let scene: Scene = from_value(path, v)?;
    scene.validate().map_err(|source| IoError::Invalid { path: path.into(), source })?;
    Ok(scene)
}

/// Parses and validates a scene-set file's text; every scene must be of the set's
/// room type.
pub fn scene_set_from_json(path: &Path, text: &str) -> Result<SceneSet, IoError> {
    scene_set_from_value(path, parse_value(path, text)?)
}

fn scene_set_from_value(path: &Path, mut v: Value) -> Result<SceneSet, IoError> {
    check_envelope(path, &mut v, SCENE_SET_FORMAT)?;
    let set: SceneSet = from_value(path, v)?;
    for (i, s) in set.scenes.iter().enumerate() {
        s.validate().map_err(|source| IoError::Invalid { path: path.into(), source })?;
        if s.room_type != set.room_type {
            return Err(IoError::Field {
                path: path.into(),
                field: format!("scenes[{i}].room_type"),
                msg: format!("expected {} like the set, found {}", set.room_type, s.room_type),
            });
        }
    }
    unique_ids(path, &set.scenes)?;
    Ok(set)
}

/// A set's rooms each have an id of their own (ids name the rooms' files): the
/// first repeated one is an error naming both positions.
fn unique_ids(path: &Path, scenes: &[Scene]) -> Result<(), IoError> {
    let mut seen = std::collections::HashMap::new();
    for (i, s) in scenes.iter().enumerate() {
        if let Some(j) = seen.insert(s.id.as_str(), i) {
            return Err(IoError::Field {
                path: path.into(),
                field: format!("scenes[{i}].id"),
                msg: format!("'{}' is also the id of scenes[{j}]: each room needs an id of its own", s.id),
            });
        }
    }
    Ok(())
}

fn read(path: &Path) -> Result<String, IoError> {
    fs::read_to_string(path).map_err(io_err(path))
}

/// Reads and validates the scene file `path` ([`scene_from_json`]); a scene-set file
/// is refused with [`IoError::Format`] ([`load_scenes`] reads either).
pub fn load_scene(path: &Path) -> Result<Scene, IoError> {
    scene_from_json(path, &read(path)?)
}

/// Reads and validates the scene-set file `path` ([`scene_set_from_json`]).
pub fn load_scene_set(path: &Path) -> Result<SceneSet, IoError> {
    scene_set_from_json(path, &read(path)?)
}

/// Loads rooms from a scene file, a scene-set file, or a folder (its `scenes.json`
/// if present, else every `*.json` scene or scene-set file in it, sorted by name,
/// except the settle report [`SETTLE_REPORT_FILE`]).
pub fn load_scenes(path: &Path) -> Result<Vec<Scene>, IoError> {
    if path.is_dir() {
        let set = path.join(SCENE_SET_FILE);
        if set.is_file() {
            return Ok(load_scene_set(&set)?.scenes);
        }
        let mut files: Vec<PathBuf> = fs::read_dir(path)
            .map_err(io_err(path))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|e| e == "json"))
            .filter(|p| p.file_name().is_none_or(|n| n != SETTLE_REPORT_FILE))
            .collect();
        files.sort();
        let mut out = Vec::new();
        for f in files {
            out.extend(load_scenes(&f)?);
        }
        return Ok(out);
    }
    let v = parse_value(path, &read(path)?)?;
    if v.get("format").and_then(Value::as_str) == Some(SCENE_SET_FORMAT) {
        Ok(scene_set_from_value(path, v)?.scenes)
    } else {
        Ok(vec![scene_from_value(path, v)?])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::classes::RoomType;
    use crate::scene::{FeatureSource, FloorPlan, SceneObject};
    use glam::DVec2;

    fn sample() -> Scene {
        Scene {
            id: "r1".into(),
            room_type: RoomType::Bedroom,
            floor: FloorPlan::rectangle(DVec2::splat(-2.0), DVec2::splat(2.0)),
            doors: vec![],
            ceiling_height: crate::scene::DEFAULT_CEILING_M,
            objects: vec![SceneObject {
                class: "double_bed".into(),
                size: [0.9, 0.5, 1.05],
                position: [0.0, 0.5, -0.9],
                yaw: 0.0,
                feature: [0.0; 32],
                model_id: None,
            }],
            feature_source: FeatureSource::Zero,
            split: None,
        }
    }

    fn p() -> &'static Path {
        Path::new("room.json")
    }

    #[test]
    fn round_trip() {
        let s = sample();
        let text = scene_to_json(&s);
        assert_eq!(scene_from_json(p(), &text).expect("parse"), s);
    }

    #[test]
    fn errors_name_file_and_field() {
        let text = scene_to_json(&sample());
        let e = scene_from_json(p(), &text[..text.len() / 2]).unwrap_err().to_string();
        assert!(e.starts_with("room.json: not valid JSON"), "{e}");
        let bad = text.replace("double_bed", "spaceship");
        let e = scene_from_json(p(), &bad).unwrap_err().to_string();
        assert!(e.contains("objects[0].class") && e.contains("spaceship") && e.contains("'r1'"), "{e}");
        let mut zero = sample();
        zero.objects[0].size[0] = 0.0;
        let e = scene_from_json(p(), &scene_to_json(&zero)).unwrap_err().to_string();
        assert!(e.contains("objects[0].size"), "{e}");
        let bad = text.replace("\"yaw\": 0.0", "\"yaw\": \"north\"");
        let e = scene_from_json(p(), &bad).unwrap_err().to_string();
        assert!(e.contains("field 'objects[0].yaw'"), "{e}");
        let bad = text.replace("\"version\": 1", "\"version\": 7");
        let e = scene_from_json(p(), &bad).unwrap_err().to_string();
        assert!(e.contains("version"), "{e}");
        let bad = text.replace("hierrel.scene", "something.else");
        assert!(matches!(scene_from_json(p(), &bad), Err(IoError::Format { .. })));
        // NaN cannot be written in JSON; a huge number parses to inf and is rejected.
        let bad = text.replacen("2.8", "1e999", 1);
        assert!(scene_from_json(p(), &bad).is_err());
    }

    #[test]
    fn atomic_write_replaces_file() {
        let dir = std::env::temp_dir().join(format!("hierrel-io-{}", std::process::id()));
        let f = dir.join("a/b.json");
        atomic_write(&f, b"one").expect("write");
        atomic_write(&f, b"two").expect("write");
        assert_eq!(fs::read(&f).expect("read"), b"two");
        let left: Vec<_> = fs::read_dir(f.parent().expect("dir")).expect("ls").collect();
        assert_eq!(left.len(), 1);
        let _ = fs::remove_dir_all(dir);
    }

    #[test]
    fn file_stems_stay_in_their_folder_and_differ_when_ids_differ() {
        assert_eq!(file_stem("MasterBedroom-33296_a"), "MasterBedroom-33296_a");
        for id in ["../../x", "/etc/passwd", "a/b", "..", ".", "C:\\x", "a b", "é", "x%2F", "", "CON", "lpt1", "a.json"]
        {
            let s = file_stem(id);
            assert!(s.bytes().all(|b| b.is_ascii_alphanumeric() || b"-_%~".contains(&b)), "{id} -> {s}");
            assert!(!matches!(s.to_ascii_uppercase().as_str(), "CON" | "LPT1"), "{s}");
            assert_ne!(s, "", "{id}");
        }
        assert_eq!(file_stem("../x"), "%2E%2E%2Fx");
        assert_eq!(file_stem("con"), "%63on");
        // Injective: ids that are encodings of each other still differ.
        let ids = ["a/b", "a%2Fb", "a_b", "a.b", "", "%", "con", "%63on", "COM1", "COM10"];
        let stems: Vec<String> = ids.iter().map(|i| file_stem(i)).collect();
        let set: std::collections::HashSet<&String> = stems.iter().collect();
        assert_eq!(set.len(), ids.len(), "{stems:?}");
        // Long ids: bounded, and two long ids with one start still differ.
        let (a, b) = ("é".repeat(200) + "a", "é".repeat(200) + "b");
        let (sa, sb) = (file_stem(&a), file_stem(&b));
        assert!(sa.len() <= MAX_STEM && sb.len() <= MAX_STEM && sa != sb, "{sa} {sb}");
        assert!(!sa[..sa.len() - 17].ends_with('%'));
        // Sets: the same id twice, or a clash on case-insensitive disks, names both.
        assert_eq!(file_stems(["a", "b/c"]).expect("distinct ids"), vec!["a", "b%2Fc"]);
        let e = file_stems(["r1", "r2", "r1"]).unwrap_err();
        assert!(e.contains("rooms 0 and 2") && e.contains("'r1'"), "{e}");
        let e = file_stems(["Bed", "bed"]).unwrap_err();
        assert!(e.contains("'Bed'") && e.contains("'bed'") && e.contains("letter case"), "{e}");
        // A scene set with one id twice is refused on reading and on writing.
        let set = SceneSet {
            room_type: RoomType::Bedroom,
            feature_source: FeatureSource::Zero,
            provenance: String::new(),
            scenes: vec![sample(), Scene { id: "r2".into(), ..sample() }, sample()],
        };
        let dir = std::env::temp_dir().join(format!("hierrel-dup-{}", std::process::id()));
        let f = dir.join("scenes.json");
        let e = save_scene_set(&f, &set).unwrap_err().to_string();
        assert!(e.contains("scenes[2].id") && e.contains("scenes[0]") && !f.exists(), "{e}");
        let text = serde_json::to_string(&with_envelope(&set, SCENE_SET_FORMAT)).expect("json");
        let e = scene_set_from_json(&f, &text).unwrap_err().to_string();
        assert!(e.contains("scenes[2].id") && e.contains("'r1'"), "{e}");
        let _ = fs::remove_dir_all(dir);
    }

    #[test]
    fn a_folder_lock_excludes_a_second_writer_and_a_dead_ones_lock_is_taken_over() {
        let dir = std::env::temp_dir().join(format!("hierrel-lock-{}", std::process::id()));
        let a = FolderLock::acquire(&dir, "generate").expect("first");
        let e = FolderLock::acquire(&dir, "generate").unwrap_err().to_string();
        assert!(e.contains("another hierrel command") && e.contains("generate"), "{e}");
        drop(a);
        assert!(!dir.join(LOCK_FILE).exists());
        let b = FolderLock::acquire(&dir, "train").expect("after release");
        drop(b);
        if Path::new("/proc/self").exists() {
            // pid 4294967 does not run (above Linux's pid limit).
            fs::write(dir.join(LOCK_FILE), "4294967 train").expect("stale");
            drop(FolderLock::acquire(&dir, "train").expect("stale lock taken over"));
        }
        let _ = fs::remove_dir_all(dir);
    }
}
