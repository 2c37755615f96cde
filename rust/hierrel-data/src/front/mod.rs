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
//! [`BoxCache`](crate::future::BoxCache)) × the child's scale, turned by `yaw = 2·atan2(q_y, q_w)`, moved to
//! `pos`, and expressed relative to the centre of the bounding box of the room's
//! `Floor` meshes (x, y and z). A malformed furniture, mesh or child entry drops the
//! rooms that use it, reported with file, room and field; the rest of the house and
//! the batch go on.
//!
//! The code is split by job (private sub-modules, everything public re-exported
//! here): `schema` reads the house JSON, `rules` holds ATISS's limits and filter
//! chain, `assemble` turns model boxes into scene objects, `library` is the
//! 3D-FUTURE side ([`FutureLibrary`]), `report` what an import kept and left out,
//! and `import` the driver over house files.

mod assemble;
mod import;
mod library;
mod report;
mod rules;
mod schema;

pub use crate::splits::{parse_splits, read_splits, SplitTable};
pub use import::{import, import_scene_file, import_scene_text, import_with, read_id_list, ImportOptions};
pub use library::FutureLibrary;
pub use report::{ImportReport, RejectKind, Rejected};
pub use rules::{max_objects, room_type_matches, HEIGHT_RANGE, MIN_OBJECTS, SCALE_RANGE};

/// A room left out by a check: why, and the message for the report.
type Reject = (RejectKind, String);
