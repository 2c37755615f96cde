//! 3D-FUTURE: category strings → hierrel classes, model bounding boxes, the real
//! model-size tables, `model_info.json`, OBJ bounds and DiffuScene latents.
//!
//! The code is split by job (private sub-modules, everything public re-exported
//! here): `category` maps category strings to classes, `tables` reads the real
//! size tables and `model_info.json`, `obj` reads OBJ bounds, `cache` keeps the
//! per-folder box cache ([`BoxCache`]) and `latent` reads DiffuScene's latents.

mod cache;
mod category;
mod latent;
mod obj;
mod tables;

pub use cache::{BoxCache, MeshSummary, BOX_CACHE_FILE};
pub use category::{category_to_class, normalize_category};
pub use latent::read_latent32;
pub use obj::{obj_bounds, obj_lines, obj_vertex, parse_obj_bounds, ModelBox, ObjLines};
pub use tables::{
    build_extent_table, extents_in_metres, parse_model_info, read_model_info, read_model_tables, shipped_extent_table,
    split_csv_line, ExtentTable, ModelInfo, ModelRecord,
};
