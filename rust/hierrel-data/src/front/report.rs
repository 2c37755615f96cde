//! What an import kept and left out: the reasons a room is rejected and the
//! counters of one import.

use std::path::PathBuf;

/// Why a room was left out. The order is the order of the checks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum RejectKind {
    /// A furniture, mesh or child entry it uses has a field of the wrong shape.
    Malformed,
    /// A valid furniture child's scale lies outside [`SCALE_RANGE`](super::SCALE_RANGE).
    Scale,
    /// Outside [`MIN_OBJECTS`](super::MIN_OBJECTS)`..=`[`max_objects`](super::max_objects) valid furniture children.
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
    /// A box corner lies outside [`HEIGHT_RANGE`](super::HEIGHT_RANGE).
    Height,
    /// The room fails the scene checks ([`Scene::validate`](hierrel_scene::Scene::validate)).
    Invalid,
}

impl RejectKind {
    /// Every reason, in the order of the checks.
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

    /// The name in reports (snake case, e.g. `"unmapped_category"`).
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
    /// The house file the room is in.
    pub file: PathBuf,
    /// The room's id, `<house file stem>_<instanceid>` (`<stem>_scene.room[i]` for a
    /// room without `instanceid`).
    pub room: String,
    /// The check it failed.
    pub kind: RejectKind,
    /// What was found, naming the furniture, model or field where there is one.
    pub reason: String,
}

/// Counters of one import.
#[derive(Debug, Default, Clone, PartialEq)]
pub struct ImportReport {
    /// House files met (`*.json` under the scenes folder), bad ones included.
    pub files: usize,
    /// Files that could not be read as a house (and models whose OBJ failed, once each).
    pub bad_files: Vec<(PathBuf, String)>,
    /// Rooms of the wanted type met, duplicates and rejected ones included.
    pub rooms_seen: usize,
    /// Rooms of the wanted type left out, in the order met.
    pub rejected: Vec<Rejected>,
    /// Furniture children of wanted rooms skipped because their entry is not `"valid": true`.
    pub objects_skipped: usize,
    /// Objects of kept rooms whose model has no readable DiffuScene latent (their
    /// feature is zero).
    pub objects_without_latent: usize,
    /// Entries that no room can use (a furniture or mesh without uid, a room without
    /// type), ignored box-cache files, a cache that could not be written.
    pub warnings: Vec<String>,
    /// `raw_model.obj` files parsed.
    pub models_read: usize,
    /// Boxes taken from the box cache, their `raw_model.obj` unchanged.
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
