//! # hierrel-scene
//!
//! The scene model every part of hierrel shares, with no libtorch: room types and
//! class lists ([`classes`]), scenes and scene sets ([`scene`]), their versioned JSON
//! files ([`io`]), ground-plane geometry — oriented boxes, rotated IoU/GIoU, polygon
//! clipping and containment ([`geometry`]) — and top-down renders ([`render`]).

pub mod classes;
pub mod geometry;
pub mod io;
pub mod metrics;
pub mod plot;
pub mod render;
pub mod scene;
pub mod settle;
pub mod text;

pub use classes::RoomType;
pub use geometry::OrientedBox;
pub use scene::{
    Door, FeatureSource, FieldError, FloorPlan, Scene, SceneObject, SceneSet, Split, DEFAULT_CEILING_M, FEATURE_DIM,
};
