//! # hierrel-mesh
//!
//! Room geometry: the procedural 3D-FUTURE-style furniture library ([`catalog`],
//! [`shapes`]) with its shape features ([`feature`]), real 3D-FUTURE folders,
//! retrieval by feature ([`library`]), and glTF 2.0 export of rooms ([`export`],
//! [`glb`]).

pub mod catalog;
pub mod export;
pub mod feature;
pub mod glb;
pub mod library;
pub mod shapes;

pub use library::{Library, RetrievalMode};

/// The procedural models' features per class, for the synthetic generator.
pub fn shape_variants() -> hierrel_data::synth::ShapeVariants {
    let mut by_class: std::collections::BTreeMap<String, Vec<(String, [f32; hierrel_scene::FEATURE_DIM])>> =
        Default::default();
    for m in library::procedural_models() {
        by_class.entry(m.class.to_string()).or_default().push((m.model_id, m.feature));
    }
    hierrel_data::synth::ShapeVariants {
        source: hierrel_scene::FeatureSource::MeshLibrary { library: library::PROCEDURAL_NAME.to_string() },
        by_class,
    }
}
