//! The ATISS/DiffuScene preprocessed format: one folder per room with `boxes.npz`,
//! a top-level `dataset_stats.txt` (JSON) and the split CSV, both ways. The layout
//! follows what ATISS's and DiffuScene's `preprocess_data.py` write and what their
//! `CachedThreedFront` reads (see docs/data.md, "The ATISS/DiffuScene export").
//!
//! **Folder names and ids.** ATISS names a room's folder by its `scene_uid`,
//! `<json_path>_<scene_id>` (the house file's stem, then the room's instance id), and
//! its loader keeps the folders whose `name.split("_")[1]` is listed in the split
//! CSV (`scene_id,split` rows). A room id of 3D-FRONT's form, `<stem>_<instanceid>`
//! with both parts of letters, digits and `-` only (what `import-front` makes), is
//! written exactly so: `json_path` = stem, `scene_id` = instance id. Any other id
//! (synthetic rooms, ids with several `_` or other characters, an instance id that
//! another room of the set already uses) gets `json_path` = [`OWN_PREFIX`] and
//! `scene_id` = the id with every byte outside `[A-Za-z0-9-]` written `%XX`
//! ([`escape_key`]), so `scene_id` never holds `_` and the folder splits back at
//! its one `_`. Reading inverts it: `json_path` [`OWN_PREFIX`] → the unescaped
//! `scene_id`, else `scene_uid` (a real ATISS room comes back as
//! `<stem>_<instanceid>`, the id `import-front` gives it).
//!
//! `boxes.npz` keys written, with ATISS's dtypes: `uids`, `jids` (`<U`), `scene_id`,
//! `scene_uid`, `scene_type`, `json_path` (0-d `<U`), `room_layout` (256×256×1
//! `uint8` floor mask, 255 on the floor, covering ±3.1 m for bedrooms and ±6.2 m
//! otherwise — the FID render extent), `floor_plan_vertices` (V×3 `float64`, y = 0),
//! `floor_plan_faces` (F×3 `int64`), `floor_plan_centroid` (3 `float64`),
//! `class_labels` (N×(C+2) `float32` one-hot over the classes then "start", "end"),
//! `translations`, `sizes` (half-extents), `angles` (N×1, radians) and DiffuScene's
//! `objfeats_32` (N×32), all `float32`. What the format has no place for travels in
//! keys the loaders never read: `hierrel_floor_polygon_sizes` (the floor polygons'
//! vertex counts: `floor_plan_vertices` holds the polygons one after the other),
//! `hierrel_doors` (D×5: centre x, z, width, inward x, z), `hierrel_ceiling_height`
//! and `hierrel_feature_source` (JSON), so export → import gives the room back
//! field for field. Reading accepts any numeric dtype and needs only
//! `class_labels`, `translations`, `sizes`, `angles` and the floor plan.
//!
//! The code is split by job (private sub-modules, everything public re-exported
//! here): `names` (folder names and split-CSV keys), `export` (writing),
//! `boxes` (reading one `boxes.npz`) and `folders` (reading a whole folder).

mod boxes;
mod export;
mod folders;
mod names;
#[cfg(test)]
mod tests;

pub use crate::splits::read_splits;
pub use boxes::read_room;
pub use export::{export, feature_bounds, room_layout_mask, stats_text};
pub use folders::{import, import_with_splits};
pub use names::{atiss_names, escape_key, id_from_names, unescape_key, AtissName, MAX_FOLDER_NAME};

/// The statistics file at the top of an export (JSON, ATISS's and DiffuScene's
/// `bounds_*`, class labels and counts; see [`stats_text`]).
pub const STATS_FILE: &str = "dataset_stats.txt";
/// The arrays file in each room folder (see the module docs for its keys).
pub const BOXES_FILE: &str = "boxes.npz";
/// The split CSV written beside the room folders (ATISS's `annotation_file`
/// format: `scene_id,split` rows, no header). Its name splits at `_` with a `.` in
/// the second part, which no room key holds, so ATISS's folder scan passes over it.
pub const SPLITS_FILE: &str = "dataset_splits.csv";
/// The `json_path` of rooms whose id is not of 3D-FRONT's `<stem>_<instanceid>` form.
pub const OWN_PREFIX: &str = "hierrel";
