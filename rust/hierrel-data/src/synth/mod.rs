//! The procedural room generator that stands in for 3D-FRONT.
//!
//! Deterministic by seed: room `i` of a set draws from its own ChaCha8 stream seeded
//! by `(seed, i)`, so a room does not change when the count does. Floor plans are
//! rectangles or L-shapes within the ATISS limits with one door whose clearance is
//! kept free. Furniture sizes are drawn from real 3D-FUTURE model extents
//! ([`crate::future::shipped_extent_table`]) and placed by functional groups: the bed
//! against a wall with nightstands flanking it, wardrobes against walls with their
//! doors' swing kept free, desk and chair, dressing table and chair, a sofa facing a
//! TV stand across a coffee table with armchairs and side tables around it, a dining
//! table with chairs evenly around it, sideboards against walls, lamps hung above
//! their group. No two floor objects interpenetrate and every footprint lies on the
//! floor.
//!
//! This module is the public API (configuration, set and room generation, the size
//! sampler and the shape variants). The work is split into `floorplan` (the floor,
//! its walls and the door), `placement` (the engine that puts objects against walls
//! or free on the floor without overlaps) and `recipes` (what goes into each room
//! type, with its tuning numbers in named tables).

mod floorplan;
mod placement;
mod recipes;

use crate::future::ExtentTable;
use hierrel_scene::{FeatureSource, RoomType, Scene, SceneSet};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Fewest objects a room may have: the ATISS filters drop rooms with fewer, so such
/// a room is drawn again.
const MIN_OBJECTS: usize = 3;

/// Relative size jitter applied to a real model's extents (±4 %), so that rooms
/// sharing a model do not all get exactly the same box.
const SIZE_JITTER: f64 = 0.04;

/// Draws [`SizeSampler::sample_fitting`] makes before it falls back to the smallest
/// model: enough to find a fitting model of most classes, few enough to stay fast.
const FIT_TRIES: usize = 12;

/// Extents used if a class had no models at all (cannot happen: [`SizeSampler::new`]
/// refuses such a table); half a metre is a plausible piece of furniture.
const FALLBACK_EXTENT_M: [f32; 3] = [0.5; 3];

/// Parameters of a synthetic data set.
#[derive(Debug, Clone)]
pub struct SynthConfig {
    /// The room type to generate.
    pub room: RoomType,
    /// Number of rooms (1 to [`MAX_COUNT`]).
    pub count: usize,
    /// Seed of the whole set; room `i` draws from a stream of `(seed, i)`.
    pub seed: u64,
    /// Share of rooms in the test split (the paper: 0.2).
    pub test_fraction: f64,
}

/// Most rooms one call generates (~250× the paper's largest set; a few GB of JSON).
pub const MAX_COUNT: usize = 1_000_000;

/// The paper's data-set size for a room type (3D-FRONT after the ATISS filters).
pub fn default_count(room: RoomType) -> usize {
    match room {
        RoomType::Bedroom => 4041,
        RoomType::LivingRoom => 813,
        RoomType::DiningRoom => 900,
    }
}

/// The random stream of room `index` of the set with `seed`.
fn room_rng(seed: u64, index: u64) -> ChaCha8Rng {
    // SplitMix64 of the index, so neighbouring rooms get unrelated streams.
    let mut z = index.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    ChaCha8Rng::seed_from_u64(seed ^ z ^ (z >> 31))
}

/// Shape variants per class (model id, 32-d feature), e.g. the procedural mesh
/// library's: each generated object is built as one of its class's variants.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ShapeVariants {
    /// Where the variants' features come from.
    pub source: FeatureSource,
    /// Per class, its variants: model id and 32-d shape feature.
    pub by_class: std::collections::BTreeMap<String, Vec<(String, [f32; 32])>>,
}

/// Where [`procedural_variants`] is kept.
pub const PROCEDURAL_VARIANTS_FILE: &str = "assets/data/procedural_variants.json";

/// The procedural mesh library's shape variants (model id and occupancy feature of
/// every variant mesh), as `hierrel-mesh` computes them from its meshes. The table is
/// shipped so that the stages which only need the variants (the generator, training,
/// retrieval by class) do not depend on the mesh crate; a test there checks that it
/// is exactly what the meshes give (`HIERREL_BLESS=1` re-records it).
pub fn procedural_variants() -> &'static ShapeVariants {
    static TABLE: std::sync::OnceLock<ShapeVariants> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| {
        // The table is written by a test from the meshes and parsed by another on every
        // build, so a broken file cannot ship.
        #[allow(clippy::expect_used)]
        serde_json::from_str(include_str!("../../../../assets/data/procedural_variants.json"))
            .expect("assets/data/procedural_variants.json parses (checked by hierrel-mesh's tests)")
    })
}

/// Generates a whole set with zero features (see [`synthesize_with`]).
pub fn synthesize(cfg: &SynthConfig, table: &ExtentTable) -> Result<SceneSet, String> {
    synthesize_with(cfg, table, None)
}

/// Generates a whole set: `count` rooms, the last `test_fraction` of a seeded
/// shuffle marked as test, the rest as train. With `variants`, every object is
/// built as a variant of its class drawn from the room's stream — its `model_id`
/// and `feature` are the variant's — and the set records the variants' source;
/// without, features are zero (`FeatureSource::Zero`).
pub fn synthesize_with(
    cfg: &SynthConfig,
    table: &ExtentTable,
    variants: Option<&ShapeVariants>,
) -> Result<SceneSet, String> {
    if !(1..=MAX_COUNT).contains(&cfg.count) {
        return Err(format!("count: expected 1 to {MAX_COUNT} rooms, found {}", cfg.count));
    }
    let sizes = SizeSampler::new(table, cfg.room)?;
    if let Some(v) = variants {
        for c in cfg.room.classes() {
            if v.by_class.get(*c).is_none_or(|m| m.is_empty()) {
                return Err(format!("shape variants {:?} have no model of {} class '{c}'", v.source, cfg.room));
            }
        }
    }
    let mut scenes: Vec<Scene> =
        (0..cfg.count).map(|i| generate_room(cfg.room, cfg.seed, i as u64, &sizes, variants)).collect();
    crate::dataset::assign_splits(&mut scenes, cfg.test_fraction, cfg.seed);
    Ok(SceneSet {
        room_type: cfg.room,
        feature_source: variants.map(|v| v.source.clone()).unwrap_or_default(),
        provenance: format!("hierrel synth {} count={} seed={}", cfg.room, cfg.count, cfg.seed),
        scenes,
    })
}

/// Draws real furniture sizes (full extents, metres) per class.
pub struct SizeSampler<'a> {
    table: &'a std::collections::BTreeMap<String, Vec<[f32; 3]>>,
}

impl<'a> SizeSampler<'a> {
    /// A sampler over `table`'s models of `room`; `Err` when the table lacks the room
    /// type or has no sizes for one of its classes.
    pub fn new(table: &'a ExtentTable, room: RoomType) -> Result<Self, String> {
        let t = table
            .rooms
            .get(room.name())
            .ok_or_else(|| format!("size table '{}' has no room type {}", table.source, room))?;
        for c in room.classes() {
            if t.get(*c).is_none_or(|v| v.is_empty()) {
                return Err(format!("size table '{}' has no sizes for {room} class '{c}'", table.source));
            }
        }
        Ok(Self { table: t })
    }

    /// A real model's extents for `class`, jittered by up to ±[`SIZE_JITTER`].
    fn sample(&self, class: &str, rng: &mut ChaCha8Rng) -> [f64; 3] {
        let v = &self.table[class];
        let e = v[rng.gen_range(0..v.len())];
        let j = 1.0 + rng.gen_range(-SIZE_JITTER..SIZE_JITTER);
        [e[0] as f64 * j, e[1] as f64 * j, e[2] as f64 * j]
    }

    /// Like [`Self::sample`] but only among models whose footprint fits `max`
    /// (width along x, depth along z); falls back to the smallest model of the class.
    fn sample_fitting(&self, class: &str, max: (f64, f64), rng: &mut ChaCha8Rng) -> [f64; 3] {
        for _ in 0..FIT_TRIES {
            let e = self.sample(class, rng);
            if e[0] <= max.0 && e[2] <= max.1 {
                return e;
            }
        }
        let v = &self.table[class];
        let e = v.iter().min_by(|a, b| (a[0] * a[2]).total_cmp(&(b[0] * b[2]))).copied().unwrap_or(FALLBACK_EXTENT_M);
        [e[0] as f64, e[1] as f64, e[2] as f64]
    }
}

/// Generates room `index` of a set with `seed`. Rooms that would fail the ATISS
/// filters — fewer than three objects, or a bedroom whose bed did not fit (rare,
/// tiny rooms) — are drawn again from the same stream.
pub fn generate_room(
    kind: RoomType,
    seed: u64,
    index: u64,
    sizes: &SizeSampler,
    variants: Option<&ShapeVariants>,
) -> Scene {
    let mut rng = room_rng(seed, index);
    let prefix = match kind {
        RoomType::Bedroom => "Bedroom",
        RoomType::LivingRoom => "LivingRoom",
        RoomType::DiningRoom => "DiningRoom",
    };
    loop {
        let room = recipes::furnish(kind, &mut rng, sizes);
        let has_bed = room.objects.iter().any(|o| matches!(o.class.as_str(), "double_bed" | "single_bed" | "kids_bed"));
        if room.objects.len() >= MIN_OBJECTS && (kind != RoomType::Bedroom || has_bed) {
            let mut objects = room.objects;
            if let Some(v) = variants {
                for o in &mut objects {
                    if let Some(models) = v.by_class.get(&o.class).filter(|m| !m.is_empty()) {
                        let (id, f) = &models[rng.gen_range(0..models.len())];
                        o.model_id = Some(id.clone());
                        o.feature = *f;
                    }
                }
            }
            return Scene {
                id: format!("{prefix}-synth-{seed}-{index:05}"),
                room_type: kind,
                floor: room.floor,
                doors: vec![room.door],
                ceiling_height: room.height as f32,
                objects,
                feature_source: variants.map(|v| v.source.clone()).unwrap_or_default(),
                split: None,
            };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::placement::HIGH_M;
    use super::*;
    use crate::future::shipped_extent_table;

    #[test]
    fn rooms_are_valid_and_deterministic() {
        let table = shipped_extent_table().expect("table");
        for room in RoomType::ALL {
            let cfg = SynthConfig { room, count: 60, seed: 7, test_fraction: 0.2 };
            let a = synthesize(&cfg, &table).expect("synth");
            let b = synthesize(&cfg, &table).expect("synth");
            assert_eq!(a, b);
            assert_eq!(a.split(hierrel_scene::Split::Test).count(), 12);
            for s in &a.scenes {
                s.validate().expect("valid");
                let n = s.objects.len();
                assert!((MIN_OBJECTS..=room.max_objects()).contains(&n), "{} has {n} objects", s.id);
                if room == RoomType::Bedroom {
                    assert!(s.objects.iter().any(|o| o.class.ends_with("_bed")), "{} has no bed", s.id);
                }
                let (lo, hi) = s.floor.bounds();
                assert!((hi - lo).max_element() <= room.max_floor_extent());
                assert!(s.collisions(1e-4).is_empty(), "{} has collisions", s.id);
                for o in &s.objects {
                    let fp = o.footprint();
                    if o.vertical_range().0 < HIGH_M {
                        assert!(s.floor.inside_fraction(&fp) > 0.999, "{}: {} off the floor", s.id, o.class);
                        let door = s.doors[0].clearance_zone();
                        assert!(
                            hierrel_scene::geometry::box_intersection_area(&door, &fp) < 1e-4,
                            "{}: {} blocks the door",
                            s.id,
                            o.class
                        );
                    }
                    assert!(o.vertical_range().1 <= s.ceiling_height as f64 + 1e-4);
                }
            }
        }
    }
}
