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

#[cfg(test)]
mod tests {
    /// The table the data crate ships ([`hierrel_data::synth::procedural_variants`]) is
    /// exactly what the meshes give. `HIERREL_BLESS=1` re-records it after a change to
    /// the procedural library.
    #[test]
    fn shipped_variant_table_is_the_meshes_own() {
        let computed = super::shape_variants();
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../..")
            .join(hierrel_data::synth::PROCEDURAL_VARIANTS_FILE);
        if std::env::var("HIERREL_BLESS").as_deref() == Ok("1") {
            let text = serde_json::to_string(&computed).expect("serialise") + "\n";
            hierrel_scene::io::atomic_write(&path, text.as_bytes()).expect("write");
        }
        let shipped: hierrel_data::synth::ShapeVariants =
            serde_json::from_str(&std::fs::read_to_string(&path).expect("read")).expect("parse");
        assert_eq!(shipped, computed, "{} is stale: rerun this test with HIERREL_BLESS=1", path.display());
        assert_eq!(hierrel_data::synth::procedural_variants(), &computed);
    }
}
