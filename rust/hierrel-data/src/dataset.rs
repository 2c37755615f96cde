//! The data-set pipeline: normalisation bounds, fixed-size padded object vectors,
//! 90° rotation and mirror augmentation, splits.
//!
//! Vector layout per slot (DiffuScene order): `[translation 3 | size 3 | cos θ, sin θ
//! | class one-hot C+1 | feature 32]`, so 62 numbers for bedrooms (C = 21) and 65
//! for living and dining rooms (C = 24). Translations and sizes are mapped per axis
//! to [-1, 1] by the bounds (symmetric about the room centre along x and z, so a
//! quarter turn of a room is a quarter turn of its numbers); cos/sin are raw;
//! features are mapped to [-1, 1] by one global min/max; the one-hot is ±1 (DiffuScene's
//! scaling; [`ClassCode::Binary`], 0/1, for models of card version < 3) with the last
//! entry the "empty" class. An empty slot is the empty class with every other number
//! 0 (its other class entries at the code's "off" value).
//!
//! [`canonical_order`] is the slot order: largest footprint first (the bed, the sofa,
//! the dining table), so a slot's index means the same thing in every room whatever
//! order a data source lists its objects in.

use hierrel_scene::{FieldError, RoomType, Scene, SceneObject, Split, FEATURE_DIM};
use serde::{Deserialize, Serialize};

/// Min/max bounds computed on the training (+ validation) rooms.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Bounds {
    /// `[min x, min y, min z, max x, max y, max z]` of object centroids.
    pub translations: [f32; 6],
    /// Same for half-extents.
    pub sizes: [f32; 6],
    /// `[min, max]` yaw, radians.
    pub angles: [f32; 2],
    /// `[min, max]` over every feature value.
    pub features: [f32; 2],
}

impl Bounds {
    /// Every range finite with its minimum at most its maximum (the unit-number
    /// mapping divides by the width): the field and what was expected, else `Ok`.
    pub fn validate(&self) -> Result<(), String> {
        let t = &self.translations;
        let s = &self.sizes;
        let pairs = [
            ("translations", [t[0], t[3]]),
            ("translations", [t[1], t[4]]),
            ("translations", [t[2], t[5]]),
            ("sizes", [s[0], s[3]]),
            ("sizes", [s[1], s[4]]),
            ("sizes", [s[2], s[5]]),
            ("angles", self.angles),
            ("features", self.features),
        ];
        for (field, [lo, hi]) in pairs {
            if !(lo.is_finite() && hi.is_finite() && lo <= hi && (hi - lo) < 1e6) {
                return Err(format!("bounds.{field}: expected finite ranges with min ≤ max, found {lo} .. {hi}"));
            }
        }
        Ok(())
    }

    /// The model's bounds of `scenes`: [`Bounds::min_max`] with the centroid bounds
    /// along x and z made symmetric about 0 (rooms are centred), so a quarter turn of
    /// a room is a quarter turn of its unit numbers; with `rotation_augmented` the x
    /// and z ranges are also equal (the largest).
    pub fn from_scenes<'a>(scenes: impl IntoIterator<Item = &'a Scene>, rotation_augmented: bool) -> Option<Bounds> {
        let mut b = Self::min_max(scenes, rotation_augmented)?;
        let t = &mut b.translations;
        let m = t[0].abs().max(t[3].abs()).max(t[2].abs()).max(t[5].abs());
        let (xm, zm) =
            if rotation_augmented { (m, m) } else { (t[0].abs().max(t[3].abs()), t[2].abs().max(t[5].abs())) };
        (t[0], t[3], t[2], t[5]) = (-xm, xm, -zm, zm);
        Some(b)
    }

    /// Plain per-axis minima and maxima of `scenes` (ATISS's and DiffuScene's
    /// `bounds_*`, used by the statistics and the ATISS export). With
    /// `rotation_augmented`, the x and z ranges are their union, since a 90° turn
    /// swaps the axes.
    pub fn min_max<'a>(scenes: impl IntoIterator<Item = &'a Scene>, rotation_augmented: bool) -> Option<Bounds> {
        let mut t =
            [f32::INFINITY, f32::INFINITY, f32::INFINITY, f32::NEG_INFINITY, f32::NEG_INFINITY, f32::NEG_INFINITY];
        let mut s = t;
        let mut a = [f32::INFINITY, f32::NEG_INFINITY];
        let mut f = a;
        let mut any = false;
        for sc in scenes {
            for o in &sc.objects {
                any = true;
                for k in 0..3 {
                    t[k] = t[k].min(o.position[k]);
                    t[k + 3] = t[k + 3].max(o.position[k]);
                    s[k] = s[k].min(o.size[k]);
                    s[k + 3] = s[k + 3].max(o.size[k]);
                }
                a = [a[0].min(o.yaw), a[1].max(o.yaw)];
                for v in o.feature {
                    f = [f[0].min(v), f[1].max(v)];
                }
            }
        }
        if !any {
            return None;
        }
        if rotation_augmented {
            for b in [&mut t, &mut s] {
                let (lo, hi) = (b[0].min(b[2]), b[3].max(b[5]));
                (b[0], b[2], b[3], b[5]) = (lo, lo, hi, hi);
            }
        }
        Some(Bounds { translations: t, sizes: s, angles: a, features: f })
    }
}

fn to_unit(v: f32, lo: f32, hi: f32) -> f32 {
    if hi - lo <= 1e-8 {
        0.0
    } else {
        2.0 * (v - lo) / (hi - lo) - 1.0
    }
}

fn from_unit(v: f32, lo: f32, hi: f32) -> f32 {
    (v + 1.0) * 0.5 * (hi - lo) + lo
}

/// How the class one-hot is written.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ClassCode {
    /// ±1 (DiffuScene): class and emptiness carry as much signal as the box.
    Signed,
    /// 0/1: models of card version < 3.
    Binary,
}

impl ClassCode {
    /// The value of a class entry that is not the slot's class.
    pub fn off(self) -> f32 {
        match self {
            ClassCode::Signed => -1.0,
            ClassCode::Binary => 0.0,
        }
    }
}

/// The slot layout of one room type.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlotLayout {
    /// The room type, which fixes the class list (C = 21 or 24).
    pub room: RoomType,
    /// Object slots per room (the room type's maximum unless widened).
    pub slots: usize,
    /// How the class one-hot is written.
    pub classes: ClassCode,
}

impl SlotLayout {
    /// The layout of this build's models (±1 classes).
    pub fn new(room: RoomType) -> Self {
        Self { room, slots: room.max_objects(), classes: ClassCode::Signed }
    }
    /// The layout with `slots` object slots (a model trained on larger rooms).
    pub fn with_slots(self, slots: usize) -> Self {
        Self { slots, ..self }
    }
    /// The layout with another class code (older models).
    pub fn with_classes(self, classes: ClassCode) -> Self {
        Self { classes, ..self }
    }
    /// Number of classes C of the room type (the "empty" class not counted).
    pub fn n_classes(&self) -> usize {
        self.room.classes().len()
    }
    /// Numbers per slot: 3 + 3 + 2 + (C + 1) + 32.
    pub fn dim(&self) -> usize {
        8 + self.n_classes() + 1 + FEATURE_DIM
    }
    /// Where a slot holds its translation (x, y, z, in bound units [-1, 1]).
    pub const TRANSLATION: std::ops::Range<usize> = 0..3;
    /// Where a slot holds its half-extents (x, y, z, in bound units [-1, 1]).
    pub const SIZE: std::ops::Range<usize> = 3..6;
    /// Where a slot holds cos θ, sin θ of its yaw (raw).
    pub const ANGLE: std::ops::Range<usize> = 6..8;
    /// Where a slot holds its class one-hot: the C classes, then "empty".
    pub fn class_range(&self) -> std::ops::Range<usize> {
        8..9 + self.n_classes()
    }
    /// Where a slot holds its 32-d feature (in feature-bound units [-1, 1]).
    pub fn feature_range(&self) -> std::ops::Range<usize> {
        let s = 9 + self.n_classes();
        s..s + FEATURE_DIM
    }
    /// Index of the "empty" class entry (the last of [`SlotLayout::class_range`]).
    pub fn empty_index(&self) -> usize {
        8 + self.n_classes()
    }

    /// Encodes a room into `slots × dim` numbers (row-major) and an occupancy mask.
    /// An empty room, more objects than slots, or a class not in the room type's list
    /// is an error naming the room and field.
    pub fn encode(&self, scene: &Scene, b: &Bounds) -> Result<(Vec<f32>, Vec<bool>), FieldError> {
        let err = |field: &str, expected: String| FieldError { room: scene.id.clone(), field: field.into(), expected };
        if scene.room_type != self.room {
            return Err(err("room_type", format!("{} for this layout, found {}", self.room, scene.room_type)));
        }
        if scene.objects.is_empty() {
            return Err(err("objects", "at least one object (the room is empty)".into()));
        }
        if scene.objects.len() > self.slots {
            return Err(err(
                "objects",
                format!("at most {} objects for {}, found {}", self.slots, self.room, scene.objects.len()),
            ));
        }
        let dim = self.dim();
        let mut out = vec![0.0f32; self.slots * dim];
        let mut mask = vec![false; self.slots];
        for (i, slot) in out.chunks_mut(dim).enumerate() {
            slot[self.class_range()].fill(self.classes.off());
            let Some(o) = scene.objects.get(i) else {
                slot[self.empty_index()] = 1.0;
                continue;
            };
            let c = self.room.class_index(&o.class).ok_or_else(|| {
                err(&format!("objects[{i}].class"), format!("a {} class, found '{}'", self.room, o.class))
            })?;
            mask[i] = true;
            for k in 0..3 {
                slot[k] = to_unit(o.position[k], b.translations[k], b.translations[k + 3]);
                slot[3 + k] = to_unit(o.size[k], b.sizes[k], b.sizes[k + 3]);
            }
            slot[6] = o.yaw.cos();
            slot[7] = o.yaw.sin();
            slot[8 + c] = 1.0;
            let fr = self.feature_range();
            for (d, v) in slot[fr].iter_mut().zip(o.feature) {
                *d = to_unit(v, b.features[0], b.features[1]);
            }
        }
        Ok((out, mask))
    }

    /// Decodes `slots × dim` numbers back into objects; a slot whose arg-max class
    /// is "empty" is dropped.
    pub fn decode(&self, data: &[f32], b: &Bounds) -> Vec<SceneObject> {
        let dim = self.dim();
        let classes = self.room.classes();
        data.chunks_exact(dim)
            .filter_map(|slot| {
                let cls = &slot[self.class_range()];
                let (best, _) =
                    cls.iter()
                        .enumerate()
                        .fold((0, f32::NEG_INFINITY), |acc, (i, v)| if *v > acc.1 { (i, *v) } else { acc });
                if best >= classes.len() {
                    return None;
                }
                let mut position = [0.0; 3];
                let mut size = [0.0; 3];
                for k in 0..3 {
                    position[k] = from_unit(slot[k], b.translations[k], b.translations[k + 3]);
                    size[k] = from_unit(slot[3 + k], b.sizes[k], b.sizes[k + 3]).max(1e-3);
                }
                let mut feature = [0.0; FEATURE_DIM];
                for (d, v) in feature.iter_mut().zip(&slot[self.feature_range()]) {
                    *d = from_unit(*v, b.features[0], b.features[1]);
                }
                Some(SceneObject {
                    class: classes[best].to_string(),
                    size,
                    position,
                    yaw: slot[7].atan2(slot[6]),
                    feature,
                    model_id: None,
                })
            })
            .collect()
    }
}

/// The canonical slot order of `objects`: indices sorted by footprint area, largest
/// first, ties by class name, then x, then z (stable, so equal objects keep their
/// order). Training rooms and the given objects of completion and rearrangement are
/// put in this order, so slot 0 holds the room's anchor (bed, sofa, dining table).
pub fn canonical_order(objects: &[SceneObject]) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..objects.len()).collect();
    let area = |o: &SceneObject| o.size[0] * o.size[2];
    idx.sort_by(|&a, &b| {
        let (oa, ob) = (&objects[a], &objects[b]);
        area(ob)
            .total_cmp(&area(oa))
            .then_with(|| oa.class.cmp(&ob.class))
            .then_with(|| oa.position[0].total_cmp(&ob.position[0]))
            .then_with(|| oa.position[2].total_cmp(&ob.position[2]))
    });
    idx
}

/// `scene` with its objects in [`canonical_order`].
pub fn canonicalize(scene: &mut Scene) {
    let order = canonical_order(&scene.objects);
    let mut objects: Vec<Option<SceneObject>> = std::mem::take(&mut scene.objects).into_iter().map(Some).collect();
    scene.objects = order.iter().filter_map(|&i| objects[i].take()).collect();
}

/// Rotates a whole room by `quarter_turns` × 90° about the up axis (objects, floor
/// and doors), with the ATISS angle convention.
pub fn rotate_quarter(scene: &Scene, quarter_turns: i32) -> Scene {
    let k = quarter_turns.rem_euclid(4);
    let phi = k as f64 * std::f64::consts::FRAC_PI_2;
    let (s, c) = phi.sin_cos();
    let (s, c) = (s.round() as f32, c.round() as f32);
    map_plane(scene, |[x, z]| [c * x + s * z, -s * x + c * z], |yaw| yaw + phi)
}

/// `scene` under the linear map `to` of the floor plane (positions, floor vertices,
/// door centres and inward directions) with each yaw mapped by `yaw` (then wrapped); a
/// map that flips the plane reverses the floor's rings, so that they keep their winding.
fn map_plane(scene: &Scene, to: impl Fn([f32; 2]) -> [f32; 2], yaw: impl Fn(f64) -> f64) -> Scene {
    let ([ax, az], [bx, bz]) = (to([1.0, 0.0]), to([0.0, 1.0]));
    let flips = ax * bz - az * bx < 0.0;
    let mut out = scene.clone();
    for o in &mut out.objects {
        [o.position[0], o.position[2]] = to([o.position[0], o.position[2]]);
        o.yaw = hierrel_scene::geometry::wrap_angle(yaw(o.yaw as f64)) as f32;
    }
    for poly in &mut out.floor.polygons {
        poly.iter_mut().for_each(|v| *v = to(*v));
        if flips {
            poly.reverse();
        }
    }
    for d in &mut out.doors {
        d.center = to(d.center);
        d.inward = to(d.inward);
    }
    out
}

/// Suffix of the id of a room made by [`mirror_x`].
pub const MIRRORED_ID_SUFFIX: &str = "~mirrored";

/// The room mirrored in the plane x = 0 (objects, floor and doors), the mirror
/// augmentation (`data.mirrors`): x → −x, and a yaw θ → −θ, since an object's forward
/// axis is (sin θ, cos θ) in the ATISS convention of [`rotate_quarter`]; footprints and
/// sizes are unchanged (a mirrored box is a box), the floor's rings are reversed so that
/// they keep their winding, and the objects are put back in [`canonical_order`] (its ties
/// break on x). The shape features are kept: a feature describes the mirror image of
/// its mesh, which is only retrieved by class and size when the feature is not
/// diffused. The id gets [`MIRRORED_ID_SUFFIX`].
pub fn mirror_x(scene: &Scene) -> Scene {
    let mut out = map_plane(scene, |[x, z]| [-x, z], |yaw| -yaw);
    out.id = format!("{}{MIRRORED_ID_SUFFIX}", scene.id);
    canonicalize(&mut out);
    out
}

/// `scenes`, each followed by its mirror image ([`mirror_x`]) when `mirrors`: the
/// training rooms of the mirror augmentation, room `i` at `2i` and its mirror at `2i + 1`.
pub fn with_mirrors(scenes: Vec<Scene>, mirrors: bool) -> Vec<Scene> {
    if !mirrors {
        return scenes;
    }
    scenes
        .into_iter()
        .flat_map(|s| {
            let m = mirror_x(&s);
            [s, m]
        })
        .collect()
}

/// Marks the last `test_fraction` of a seeded shuffle of `scenes` as test and the
/// rest as train (the paper: 80/20).
pub fn assign_splits(scenes: &mut [Scene], test_fraction: f64, seed: u64) {
    use rand::{Rng, SeedableRng};
    let mut order: Vec<usize> = (0..scenes.len()).collect();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0x5EED_5EED_5EED_5EED);
    for i in (1..order.len()).rev() {
        order.swap(i, rng.gen_range(0..=i));
    }
    let n_test = (scenes.len() as f64 * test_fraction.clamp(0.0, 1.0)).round() as usize;
    for (k, &i) in order.iter().enumerate() {
        scenes[i].split = Some(if k < n_test { Split::Test } else { Split::Train });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::future::shipped_extent_table;
    use crate::synth::{synthesize, SynthConfig};

    #[test]
    fn encode_decode_round_trip_and_errors() {
        let table = shipped_extent_table().expect("table");
        let set =
            synthesize(&SynthConfig { room: RoomType::LivingRoom, count: 20, seed: 3, test_fraction: 0.2 }, &table)
                .expect("synth");
        let b = Bounds::from_scenes(&set.scenes, true).expect("bounds");
        let lay = SlotLayout::new(RoomType::LivingRoom);
        assert_eq!(lay.dim(), 65);
        assert_eq!(SlotLayout::new(RoomType::Bedroom).dim(), 62);
        for s in &set.scenes {
            let (v, mask) = lay.encode(s, &b).expect("encode");
            assert_eq!(mask.iter().filter(|m| **m).count(), s.objects.len());
            assert!(v.iter().all(|x| (-1.0001..=1.0001).contains(x)));
            let back = lay.decode(&v, &b);
            assert_eq!(back.len(), s.objects.len());
            for (a, o) in back.iter().zip(&s.objects) {
                assert_eq!(a.class, o.class);
                for k in 0..3 {
                    assert!((a.position[k] - o.position[k]).abs() < 1e-4);
                    assert!((a.size[k] - o.size[k]).abs() < 1e-4);
                }
                let d = hierrel_scene::geometry::wrap_angle((a.yaw - o.yaw) as f64);
                assert!(d.abs() < 1e-4);
            }
        }
        let mut empty = set.scenes[0].clone();
        empty.objects.clear();
        assert!(lay.encode(&empty, &b).unwrap_err().to_string().contains("empty"));
        let mut many = set.scenes[0].clone();
        while many.objects.len() <= 21 {
            many.objects.push(many.objects[0].clone());
        }
        let e = lay.encode(&many, &b).unwrap_err();
        assert_eq!(e.field, "objects");
        assert!(e.expected.contains("at most 21"));
    }

    #[test]
    fn signed_classes_symmetric_bounds_and_quarter_turns_in_unit_space() {
        let table = shipped_extent_table().expect("table");
        let set = synthesize(&SynthConfig { room: RoomType::Bedroom, count: 12, seed: 2, test_fraction: 0.0 }, &table)
            .expect("synth");
        let b = Bounds::from_scenes(&set.scenes, true).expect("bounds");
        let t = b.translations;
        assert_eq!((t[0], t[2]), (-t[3], -t[3]));
        assert_eq!(t[5], t[3]);
        let lay = SlotLayout::new(RoomType::Bedroom);
        let (dim, cr) = (lay.dim(), lay.class_range());
        let s = &set.scenes[0];
        let (v, mask) = lay.encode(s, &b).expect("encode");
        for (i, slot) in v.chunks(dim).enumerate() {
            let cls = &slot[cr.clone()];
            assert_eq!(cls.iter().filter(|c| **c == 1.0).count(), 1, "slot {i}");
            assert_eq!(cls.iter().filter(|c| **c == -1.0).count(), cls.len() - 1, "slot {i}");
            assert_eq!(mask[i], slot[lay.empty_index()] == -1.0);
            if !mask[i] {
                assert!(slot[..8].iter().chain(&slot[lay.feature_range()]).all(|x| *x == 0.0));
            }
        }
        // The binary code of older models: 0/1.
        let (vb, _) = lay.with_classes(ClassCode::Binary).encode(s, &b).expect("encode");
        assert!(vb.chunks(dim).all(|slot| slot[cr.clone()].iter().all(|c| *c == 0.0 || *c == 1.0)));
        assert_eq!(lay.with_classes(ClassCode::Binary).decode(&vb, &b), lay.decode(&v, &b));
        // With symmetric bounds a quarter turn of the room is a quarter turn of its
        // unit x/z numbers, and stays inside [-1, 1].
        for sc in &set.scenes {
            let (v0, _) = lay.encode(sc, &b).expect("encode");
            let (v1, _) = lay.encode(&rotate_quarter(sc, 1), &b).expect("encode");
            for (a, r) in v0.chunks(dim).zip(v1.chunks(dim)).take(sc.objects.len()) {
                assert!((r[0] - a[2]).abs() < 1e-5 && (r[2] + a[0]).abs() < 1e-5, "{:?} {:?}", &a[..3], &r[..3]);
                assert!(r[..3].iter().all(|x| x.abs() <= 1.0 + 1e-6));
            }
        }
    }

    #[test]
    fn canonical_order_puts_the_largest_first_and_is_a_permutation() {
        let table = shipped_extent_table().expect("table");
        let set = synthesize(&SynthConfig { room: RoomType::Bedroom, count: 20, seed: 4, test_fraction: 0.0 }, &table)
            .expect("synth");
        for s in &set.scenes {
            let mut reversed = s.clone();
            reversed.objects.reverse();
            let mut a = s.clone();
            canonicalize(&mut a);
            canonicalize(&mut reversed);
            assert_eq!(a.objects, reversed.objects, "{}: the order does not depend on the input order", s.id);
            let area = |o: &SceneObject| o.size[0] * o.size[2];
            assert!(a.objects.windows(2).all(|w| area(&w[0]) >= area(&w[1])));
            let mut ids = canonical_order(&s.objects);
            ids.sort();
            assert_eq!(ids, (0..s.objects.len()).collect::<Vec<_>>());
            if s.objects.iter().any(|o| o.class.ends_with("_bed")) {
                assert!(a.objects[0].class.ends_with("_bed"), "{}: {:?}", s.id, a.objects[0].class);
            }
        }
    }

    #[test]
    fn mirror_reflects_every_footprint_and_is_an_involution() {
        use glam::DVec2;
        let table = shipped_extent_table().expect("table");
        for room in [RoomType::LivingRoom, RoomType::Bedroom] {
            let set = synthesize(&SynthConfig { room, count: 6, seed: 2, test_fraction: 0.2 }, &table).expect("synth");
            for s in &set.scenes {
                let m = mirror_x(s);
                assert_eq!(m.id, format!("{}~mirrored", s.id));
                assert_eq!(m.objects.len(), s.objects.len());
                assert!((m.floor.area() - s.floor.area()).abs() < 1e-6);
                let signed = |f: &hierrel_scene::FloorPlan| {
                    f.polygons_f64().iter().map(|p| hierrel_scene::geometry::signed_area(p)).sum::<f64>()
                };
                assert!((signed(&m.floor) - signed(&s.floor)).abs() < 1e-6, "the rings keep their winding");
                // Every mirrored footprint's corners are an original footprint's corners
                // with x negated (the objects are reordered, so matched by corner sets).
                let key = |o: &SceneObject, flip: f64| {
                    let mut c: Vec<(i64, i64)> = o
                        .footprint()
                        .corners()
                        .iter()
                        .map(|p| ((flip * p.x * 1e4).round() as i64, (p.y * 1e4).round() as i64))
                        .collect();
                    c.sort();
                    (o.class.clone(), c)
                };
                let mut a: Vec<_> = s.objects.iter().map(|o| key(o, -1.0)).collect();
                let mut b: Vec<_> = m.objects.iter().map(|o| key(o, 1.0)).collect();
                a.sort();
                b.sort();
                assert_eq!(a, b, "{}", s.id);
                // The forward axis (sin θ, cos θ) is mirrored with the room.
                for o in &m.objects {
                    let src = s
                        .objects
                        .iter()
                        .find(|p| {
                            p.class == o.class
                                && (p.position[0] + o.position[0]).abs() < 1e-6
                                && p.position[2] == o.position[2]
                        })
                        .expect("source object");
                    let f = |y: f32| DVec2::new((y as f64).sin(), (y as f64).cos());
                    let (fs, fm) = (f(src.yaw), f(o.yaw));
                    assert!((fs.x + fm.x).abs() < 1e-5 && (fs.y - fm.y).abs() < 1e-5);
                }
                for (d, e) in m.doors.iter().zip(&s.doors) {
                    assert_eq!((d.center[0], d.inward[0]), (-e.center[0], -e.inward[0]));
                }
                for o in &m.objects {
                    assert!(m.floor.inside_fraction(&o.footprint()) > 0.999 || o.vertical_range().0 > 1.8);
                }
                assert_eq!(m.collisions(1e-4).len(), s.collisions(1e-4).len());
                let identity: Vec<usize> = (0..m.objects.len()).collect();
                assert_eq!(canonical_order(&m.objects), identity, "canonical order");
                let mut s = s.clone();
                canonicalize(&mut s);
                let back = mirror_x(&m);
                for (a, b) in back.objects.iter().zip(&s.objects) {
                    assert_eq!(a.class, b.class);
                    assert!((a.position[0] - b.position[0]).abs() < 1e-6 && a.position[2] == b.position[2]);
                    assert!(hierrel_scene::geometry::wrap_angle((a.yaw - b.yaw) as f64).abs() < 1e-5);
                }
                assert_eq!(back.floor.polygons, s.floor.polygons);
            }
            let both = with_mirrors(set.scenes.clone(), true);
            assert_eq!(both.len(), 2 * set.scenes.len());
            assert_eq!(both[3].id, format!("{}~mirrored", set.scenes[1].id));
            assert_eq!(with_mirrors(set.scenes.clone(), false).len(), set.scenes.len());
        }
    }

    #[test]
    fn quarter_turn_preserves_geometry() {
        let table = shipped_extent_table().expect("table");
        let set = synthesize(&SynthConfig { room: RoomType::Bedroom, count: 5, seed: 1, test_fraction: 0.2 }, &table)
            .expect("synth");
        for s in &set.scenes {
            for k in 1..4 {
                let r = rotate_quarter(s, k);
                assert!((r.floor.area() - s.floor.area()).abs() < 1e-3);
                for o in &r.objects {
                    assert!(r.floor.inside_fraction(&o.footprint()) > 0.999 || o.vertical_range().0 > 1.8);
                }
                assert_eq!(r.collisions(1e-4).len(), s.collisions(1e-4).len());
            }
            let back = rotate_quarter(&rotate_quarter(s, 1), 3);
            for (a, b) in back.objects.iter().zip(&s.objects) {
                assert!((a.position[0] - b.position[0]).abs() < 1e-5 && (a.position[2] - b.position[2]).abs() < 1e-5);
            }
        }
    }
}
