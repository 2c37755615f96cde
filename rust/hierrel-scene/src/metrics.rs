//! The geometric metrics of the paper (no images, no libtorch):
//!
//! * **Col_obj / Col_scene** — PhyScene's box variant: two objects collide when
//!   their rotated ground-plane footprints overlap by more than [`COLLISION_TOL`]
//!   m² *and* their vertical extents overlap by more than [`COLLISION_TOL`] m.
//!   Col_obj is the share of objects that collide with at least one other, Col_scene
//!   the share of rooms with at least one collision.
//! * **R_out** — the share of objects whose footprint leaves the floor plan by more
//!   than [`OUT_TOL`] of its area (hanging lamps included: they hang inside the room).
//! * **CKL** — `Σ_c p_c log(p_c / q_c)`, p the reference class frequencies over all
//!   objects, q the generated ones; zero generated counts are smoothed by adding
//!   [`CKL_SMOOTHING`] to every count of both sides. Reports ×100 as the paper.
//! * **D_obj** — class pairs that co-occur in more than half of the reference rooms
//!   ("frequent pairs"; a class with itself when it appears twice in more than half);
//!   per pair, the distances between the ground-plane centroids of every instance
//!   pair, normalised by the reference translation range (each axis mapped to
//!   [−1, 1], as the training data are), a Gaussian KDE with Scott's bandwidth, and
//!   its expected value over `[0, 2√2]` (the KDE renormalised to that interval);
//!   D_obj is the mean absolute difference of the expectations, generated vs
//!   reference, over the frequent pairs.
//! * **Contacts** (a diagnostic, not a paper metric) — how precisely a model places
//!   one class beside another: per ordered class pair, each object's
//!   [`crate::geometry::signed_gap`] to its nearest neighbour of the other class that
//!   shares its height range (so a pendant lamp over a bed is no neighbour), as
//!   quantiles beside the data's; and the colliding pairs by class pair.

use crate::classes::RoomType;
use crate::scene::Scene;
use std::collections::{BTreeMap, HashMap};

/// Overlap tolerance of collisions: square metres of footprint and metres of height.
pub const COLLISION_TOL: f64 = 1e-4;
/// Share of a footprint that may leave the floor before the object counts as out.
pub const OUT_TOL: f64 = 0.01;
/// Added to every class count before CKL.
pub const CKL_SMOOTHING: f64 = 1e-6;
/// Upper end of the D_obj KDE support: the diagonal of the normalised square.
pub const DISTANCE_MAX: f64 = 2.0 * std::f64::consts::SQRT_2;

/// Col_obj and Col_scene of a set of rooms, plus the colliding object indices per room.
#[derive(Debug, Clone, PartialEq)]
pub struct Collisions {
    /// Col_obj: share of all objects of all rooms that collide with at least one
    /// other, in `[0, 1]` (0 when there are no objects).
    pub col_obj: f64,
    /// Col_scene: share of rooms with at least one colliding pair, in `[0, 1]` (0 for
    /// no rooms).
    pub col_scene: f64,
    /// Per room, in input order: the indices of its objects that collide with at
    /// least one other, ascending (empty for a room without collision).
    pub colliding: Vec<Vec<usize>>,
    /// Of every colliding pair, how deep the two footprints interpenetrate (metres,
    /// [`crate::geometry::penetration_depth`]): centimetres say a contact the model
    /// blurs, tens of centimetres an object placed in another.
    pub depths_m: Vec<f64>,
    /// The colliding pairs by class pair, most frequent first.
    pub by_class_pair: Vec<CollidingClassPair>,
}

/// The colliding pairs of one class pair (the two names in alphabetical order).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CollidingClassPair {
    /// First class, alphabetically.
    pub a: String,
    /// Second class (equal to `a` for two instances of one class).
    pub b: String,
    /// Colliding pairs of these two classes over all rooms.
    pub pairs: usize,
    /// Their share of all colliding pairs, in `[0, 1]`.
    pub share: f64,
    /// Median interpenetration depth of these pairs, metres.
    pub depth_median_m: f64,
}

/// Col_obj and Col_scene of `scenes` under the box rule at [`COLLISION_TOL`] (module
/// docs), with each room's colliding objects and every colliding pair's depth.
pub fn collisions(scenes: &[Scene]) -> Collisions {
    let (mut objs, mut hit_objs, mut hit_scenes) = (0usize, 0usize, 0usize);
    let mut colliding = Vec::with_capacity(scenes.len());
    let mut depths_m = Vec::new();
    let mut by_pair: BTreeMap<(String, String), Vec<f64>> = BTreeMap::new();
    for s in scenes {
        let mut hit = vec![false; s.objects.len()];
        for (i, j) in s.collisions(COLLISION_TOL) {
            hit[i] = true;
            hit[j] = true;
            let depth = crate::geometry::penetration_depth(&s.objects[i].footprint(), &s.objects[j].footprint());
            depths_m.push(depth);
            let (a, b) = (&s.objects[i].class, &s.objects[j].class);
            let key = if a <= b { (a.clone(), b.clone()) } else { (b.clone(), a.clone()) };
            by_pair.entry(key).or_default().push(depth);
        }
        let idx: Vec<usize> = hit.iter().enumerate().filter(|(_, h)| **h).map(|(i, _)| i).collect();
        objs += s.objects.len();
        hit_objs += idx.len();
        hit_scenes += usize::from(!idx.is_empty());
        colliding.push(idx);
    }
    Collisions {
        col_obj: hit_objs as f64 / objs.max(1) as f64,
        col_scene: hit_scenes as f64 / scenes.len().max(1) as f64,
        colliding,
        by_class_pair: {
            let mut rows: Vec<CollidingClassPair> = by_pair
                .into_iter()
                .map(|((a, b), d)| CollidingClassPair {
                    a,
                    b,
                    pairs: d.len(),
                    share: d.len() as f64 / depths_m.len().max(1) as f64,
                    depth_median_m: quantile(&d, 0.5).unwrap_or(0.0),
                })
                .collect();
            // Stable: ties stay in alphabetical order.
            rows.sort_by_key(|r| std::cmp::Reverse(r.pairs));
            rows
        },
        depths_m,
    }
}

/// A reference contact is a class pair whose median nearest-neighbour gap in the
/// reference rooms is at most this (metres): objects the data stands side by side.
pub const CONTACT_MAX_GAP_M: f64 = 0.3;
/// ... over at least this many reference instances.
pub const CONTACT_MIN_COUNT: usize = 20;

/// Quantiles of nearest-neighbour gaps (metres; negative: interpenetrating).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct GapQuantiles {
    /// Objects measured (each to its nearest neighbour of the other class).
    pub n: usize,
    /// 5th percentile.
    pub p5: f64,
    /// 25th percentile.
    pub p25: f64,
    /// Median.
    pub median: f64,
    /// 75th percentile.
    pub p75: f64,
    /// 95th percentile.
    pub p95: f64,
    /// Share of the objects whose footprint interpenetrates the neighbour's by more
    /// than 1 mm, in `[0, 1]`.
    pub overlapping: f64,
}

impl GapQuantiles {
    /// The quantiles of `gaps`; `None` for none.
    pub fn of(gaps: &[f64]) -> Option<Self> {
        let q = quantiles(gaps, &[0.05, 0.25, 0.5, 0.75, 0.95])?;
        Some(Self {
            n: gaps.len(),
            p5: q[0],
            p25: q[1],
            median: q[2],
            p75: q[3],
            p95: q[4],
            overlapping: gaps.iter().filter(|g| **g < -1e-3).count() as f64 / gaps.len() as f64,
        })
    }

    /// The interquartile range, metres.
    pub fn iqr(&self) -> f64 {
        self.p75 - self.p25
    }
}

/// One ordered class pair's nearest-neighbour gaps, generated beside reference.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ContactRow {
    /// The class measured from (each of its objects once).
    pub class: String,
    /// The neighbour class (may equal `class`: the nearest other instance).
    pub neighbour: String,
    /// Over the reference rooms.
    pub reference: GapQuantiles,
    /// Over the generated rooms; `None` when no generated object has such a neighbour.
    pub generated: Option<GapQuantiles>,
}

/// Every object's gap to its nearest neighbour of each class, keyed by (class,
/// neighbour class). Neighbours share the object's height range (beyond
/// [`COLLISION_TOL`]): only they can collide with it.
fn nearest_gaps(scenes: &[Scene]) -> BTreeMap<(String, String), Vec<f64>> {
    let mut out: BTreeMap<(String, String), Vec<f64>> = BTreeMap::new();
    for s in scenes {
        let boxes: Vec<_> = s.objects.iter().map(|o| (o.footprint(), o.vertical_range())).collect();
        for (i, o) in s.objects.iter().enumerate() {
            let mut nearest: BTreeMap<&str, f64> = BTreeMap::new();
            for (j, n) in s.objects.iter().enumerate() {
                let ((fa, (a0, a1)), (fb, (b0, b1))) = (&boxes[i], &boxes[j]);
                if i == j || a1.min(*b1) - a0.max(*b0) <= COLLISION_TOL {
                    continue;
                }
                let g = crate::geometry::signed_gap(fa, fb);
                let e = nearest.entry(n.class.as_str()).or_insert(f64::INFINITY);
                *e = e.min(g);
            }
            for (c, g) in nearest {
                out.entry((o.class.clone(), c.to_string())).or_default().push(g);
            }
        }
    }
    out
}

/// Contacts: for every class pair the reference rooms stand side by side (median
/// nearest gap at most [`CONTACT_MAX_GAP_M`] over at least [`CONTACT_MIN_COUNT`]
/// objects), the gap quantiles of the generated rooms beside the reference's, in the
/// direction with more reference objects; tightest reference contacts first.
pub fn contacts(generated: &[Scene], reference: &[Scene]) -> Vec<ContactRow> {
    let (g, r) = (nearest_gaps(generated), nearest_gaps(reference));
    let contact: BTreeMap<(String, String), GapQuantiles> = r
        .into_iter()
        .filter_map(|(key, gaps)| GapQuantiles::of(&gaps).map(|q| (key, q)))
        .filter(|(_, q)| q.n >= CONTACT_MIN_COUNT && q.median <= CONTACT_MAX_GAP_M)
        .collect();
    // One direction per class pair: the one with more reference objects (each
    // nightstand to its bed rather than each bed to its nearer nightstand); a tie
    // keeps the alphabetical first.
    let kept = |(a, b): &(String, String), q: &GapQuantiles| match contact.get(&(b.clone(), a.clone())) {
        Some(back) if a != b => q.n > back.n || (q.n == back.n && a < b),
        _ => true,
    };
    let mut rows: Vec<ContactRow> = contact
        .iter()
        .filter(|(key, q)| kept(key, q))
        .map(|(key, q)| ContactRow {
            class: key.0.clone(),
            neighbour: key.1.clone(),
            reference: q.clone(),
            generated: g.get(key).and_then(|v| GapQuantiles::of(v)),
        })
        .collect();
    rows.sort_by(|a, b| a.reference.median.total_cmp(&b.reference.median));
    rows
}

/// The `q`-quantile of `v` (nearest rank), `None` for no values.
pub fn quantile(v: &[f64], q: f64) -> Option<f64> {
    quantiles(v, &[q]).map(|x| x[0])
}

/// Several nearest-rank quantiles of `v` from one sort (non-finite values dropped);
/// `None` for no values.
pub fn quantiles(v: &[f64], qs: &[f64]) -> Option<Vec<f64>> {
    let mut s: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if s.is_empty() {
        return None;
    }
    s.sort_by(f64::total_cmp);
    let last = s.len() - 1;
    Some(qs.iter().map(|q| s[((q * last as f64).round() as usize).min(last)]).collect())
}

/// R_out and the out-of-floor object indices per room.
pub fn out_of_floor(scenes: &[Scene]) -> (f64, Vec<Vec<usize>>) {
    let (mut objs, mut out) = (0usize, 0usize);
    let mut per = Vec::with_capacity(scenes.len());
    for s in scenes {
        let idx: Vec<usize> = s
            .objects
            .iter()
            .enumerate()
            .filter(|(_, o)| s.floor.inside_fraction(&o.footprint()) < 1.0 - OUT_TOL)
            .map(|(i, _)| i)
            .collect();
        objs += s.objects.len();
        out += idx.len();
        per.push(idx);
    }
    (out as f64 / objs.max(1) as f64, per)
}

/// Doors blocked: the share of rooms with a door in which an object below
/// [`DOOR_HEIGHT_M`](crate::settle::DOOR_HEIGHT_M) overlaps a door's clearance zone
/// ([`Door::clearance_zone`](crate::scene::Door::clearance_zone)) by more than
/// [`COLLISION_TOL`] m² — the settle step's rule, which the data keeps in every room;
/// `None` when no room has a door.
pub fn doors_blocked(scenes: &[Scene]) -> Option<f64> {
    let with_doors: Vec<&Scene> = scenes.iter().filter(|s| !s.doors.is_empty()).collect();
    let blocked = with_doors
        .iter()
        .filter(|s| {
            let zones: Vec<_> = s.doors.iter().map(|d| d.clearance_zone()).collect();
            s.objects.iter().any(|o| door_zone_overlap(o, &zones) > COLLISION_TOL)
        })
        .count();
    (!with_doors.is_empty()).then(|| blocked as f64 / with_doors.len() as f64)
}

/// The area (m²) of `o`'s footprint inside the door clearance zones `zones`; 0 for an
/// object whose bottom is at or above [`DOOR_HEIGHT_M`](crate::settle::DOOR_HEIGHT_M)
/// (a pendant lamp). The rule of [`doors_blocked`] and of the settle step.
pub fn door_zone_overlap(o: &crate::scene::SceneObject, zones: &[crate::geometry::OrientedBox]) -> f64 {
    if o.vertical_range().0 >= crate::settle::DOOR_HEIGHT_M {
        return 0.0;
    }
    let fp = o.footprint();
    zones.iter().map(|z| crate::geometry::box_intersection_area(&fp, z)).sum()
}

/// Object counts per class over `scenes`, in the room type's class order.
pub fn class_counts(scenes: &[Scene], room: RoomType) -> Vec<f64> {
    let mut counts = vec![0.0; room.classes().len()];
    for o in scenes.iter().flat_map(|s| &s.objects) {
        if let Some(c) = room.class_index(&o.class) {
            counts[c] += 1.0;
        }
    }
    counts
}

/// `Σ p log(p/q)` of two count-derived distributions, each count smoothed.
pub fn kl_divergence(p_counts: &[f64], q_counts: &[f64]) -> f64 {
    let norm = |v: &[f64]| {
        let s: f64 = v.iter().map(|x| x + CKL_SMOOTHING).sum();
        v.iter().map(|x| (x + CKL_SMOOTHING) / s).collect::<Vec<_>>()
    };
    let (p, q) = (norm(p_counts), norm(q_counts));
    p.iter().zip(&q).filter(|(pi, _)| **pi > 0.0).map(|(pi, qi)| pi * (pi / qi).ln()).sum()
}

/// CKL of generated vs reference rooms (not yet ×100).
pub fn ckl(generated: &[Scene], reference: &[Scene], room: RoomType) -> f64 {
    kl_divergence(&class_counts(reference, room), &class_counts(generated, room))
}

/// Scott's bandwidth of a 1-D sample: `σ̂ · n^(−1/5)` (scipy's gaussian_kde default).
pub fn scott_bandwidth(x: &[f64]) -> f64 {
    let n = x.len() as f64;
    if x.len() < 2 {
        return 1.0;
    }
    let mean = x.iter().sum::<f64>() / n;
    let var = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
    var.sqrt() * n.powf(-0.2)
}

/// A Gaussian KDE of a 1-D sample with Scott's bandwidth.
#[derive(Debug, Clone)]
pub struct Kde {
    /// The sample points, each the centre of one kernel (for D_obj: normalised
    /// centroid distances).
    pub samples: Vec<f64>,
    /// Standard deviation of every Gaussian kernel, in the samples' unit.
    pub bandwidth: f64,
}

impl Kde {
    /// The KDE of `samples` with Scott's bandwidth ([`scott_bandwidth`]: 1 for fewer
    /// than two samples), floored at 1e-6 so that equal samples still give a density.
    pub fn new(samples: Vec<f64>) -> Self {
        let bandwidth = scott_bandwidth(&samples).max(1e-6);
        Self { samples, bandwidth }
    }

    /// The density at `x`.
    pub fn pdf(&self, x: f64) -> f64 {
        let h = self.bandwidth;
        let n = self.samples.len().max(1) as f64;
        let c = 1.0 / (h * (2.0 * std::f64::consts::PI).sqrt() * n);
        self.samples.iter().map(|s| (-0.5 * ((x - s) / h).powi(2)).exp()).sum::<f64>() * c
    }

    /// The density on `n` evenly spaced points of `[lo, hi]`.
    pub fn curve(&self, lo: f64, hi: f64, n: usize) -> Vec<(f64, f64)> {
        (0..n).map(|i| lo + (hi - lo) * i as f64 / (n - 1).max(1) as f64).map(|x| (x, self.pdf(x))).collect()
    }

    /// `E[x]` under the KDE restricted (and renormalised) to `[lo, hi]`, by the
    /// trapezoidal rule on 512 intervals.
    pub fn expectation(&self, lo: f64, hi: f64) -> f64 {
        let c = self.curve(lo, hi, 513);
        let (mut m0, mut m1) = (0.0, 0.0);
        for w in c.windows(2) {
            let dx = w[1].0 - w[0].0;
            m0 += 0.5 * (w[0].1 + w[1].1) * dx;
            m1 += 0.5 * (w[0].0 * w[0].1 + w[1].0 * w[1].1) * dx;
        }
        if m0 > 0.0 {
            m1 / m0
        } else {
            f64::NAN
        }
    }
}

/// Per-axis normalisation of ground-plane positions to [−1, 1].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlaneNorm {
    /// Values mapped to −1: the smallest x (`[0]`) and z (`[1]`), metres.
    pub lo: [f64; 2],
    /// Values mapped to +1: the largest x (`[0]`) and z (`[1]`), metres.
    pub hi: [f64; 2],
}

impl PlaneNorm {
    /// The x/z range of the object centroids of `scenes`.
    pub fn of(scenes: &[Scene]) -> Self {
        let mut lo = [f64::INFINITY; 2];
        let mut hi = [f64::NEG_INFINITY; 2];
        for o in scenes.iter().flat_map(|s| &s.objects) {
            for (k, v) in [o.position[0] as f64, o.position[2] as f64].into_iter().enumerate() {
                lo[k] = lo[k].min(v);
                hi[k] = hi[k].max(v);
            }
        }
        if !lo[0].is_finite() {
            return Self { lo: [-1.0; 2], hi: [1.0; 2] };
        }
        Self { lo, hi }
    }

    fn apply(&self, x: f64, z: f64) -> [f64; 2] {
        let f = |v: f64, k: usize| {
            let span = (self.hi[k] - self.lo[k]).max(1e-9);
            2.0 * (v - self.lo[k]) / span - 1.0
        };
        [f(x, 0), f(z, 1)]
    }
}

/// A class pair `(a, b)` with `a ≤ b` in class order.
pub type ClassPair = (String, String);

/// The class pairs co-occurring in more than half of `reference`.
pub fn frequent_pairs(reference: &[Scene], room: RoomType) -> Vec<ClassPair> {
    let classes = room.classes();
    let mut rooms_with: BTreeMap<(usize, usize), usize> = BTreeMap::new();
    for s in reference {
        let mut count: HashMap<usize, usize> = HashMap::new();
        for o in &s.objects {
            if let Some(c) = room.class_index(&o.class) {
                *count.entry(c).or_default() += 1;
            }
        }
        let present: Vec<usize> = {
            let mut v: Vec<usize> = count.keys().copied().collect();
            v.sort_unstable();
            v
        };
        for (i, &a) in present.iter().enumerate() {
            if count[&a] >= 2 {
                *rooms_with.entry((a, a)).or_default() += 1;
            }
            for &b in &present[i + 1..] {
                *rooms_with.entry((a, b)).or_default() += 1;
            }
        }
    }
    let half = reference.len() as f64 / 2.0;
    rooms_with
        .into_iter()
        .filter(|(_, n)| *n as f64 > half)
        .map(|((a, b), _)| (classes[a].to_string(), classes[b].to_string()))
        .collect()
}

/// The normalised centroid distances of every instance pair of `pair` in `scenes`.
pub fn pair_distances(scenes: &[Scene], pair: &ClassPair, norm: &PlaneNorm) -> Vec<f64> {
    let mut out = Vec::new();
    for s in scenes {
        let pts = |c: &str| -> Vec<(usize, [f64; 2])> {
            s.objects
                .iter()
                .enumerate()
                .filter(|(_, o)| o.class == c)
                .map(|(i, o)| (i, norm.apply(o.position[0] as f64, o.position[2] as f64)))
                .collect()
        };
        let (a, b) = (pts(&pair.0), pts(&pair.1));
        for (i, p) in &a {
            for (j, q) in &b {
                if pair.0 == pair.1 && j <= i {
                    continue;
                }
                out.push(((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt());
            }
        }
    }
    out
}

/// One frequent pair's distance distributions.
#[derive(Debug, Clone)]
pub struct PairStats {
    /// The frequent class pair.
    pub pair: ClassPair,
    /// KDE of the pair's normalised centroid distances in the reference rooms; `None`
    /// when they hold no instance pair.
    pub reference: Option<Kde>,
    /// The same over the generated rooms; `None` when they hold no instance pair.
    pub generated: Option<Kde>,
    /// Expected distance under `reference` over `[0, DISTANCE_MAX]`, normalised
    /// units; NaN when `reference` is `None`.
    pub expected_reference: f64,
    /// Expected distance under `generated` over `[0, DISTANCE_MAX]`, normalised
    /// units; NaN when `generated` is `None`.
    pub expected_generated: f64,
}

/// D_obj and the per-pair statistics behind it. Pairs absent from every generated
/// room count with the full support length as their difference (the worst case),
/// so dropping a frequent pair is never rewarded.
pub fn d_obj(generated: &[Scene], reference: &[Scene], room: RoomType) -> (f64, Vec<PairStats>) {
    let norm = PlaneNorm::of(reference);
    let mut stats = Vec::new();
    let mut diffs = Vec::new();
    for pair in frequent_pairs(reference, room) {
        let kde = |sc: &[Scene]| {
            let d = pair_distances(sc, &pair, &norm);
            (!d.is_empty()).then(|| Kde::new(d))
        };
        let (r, g) = (kde(reference), kde(generated));
        let er = r.as_ref().map_or(f64::NAN, |k| k.expectation(0.0, DISTANCE_MAX));
        let eg = g.as_ref().map_or(f64::NAN, |k| k.expectation(0.0, DISTANCE_MAX));
        diffs.push(if eg.is_finite() && er.is_finite() { (eg - er).abs() } else { DISTANCE_MAX });
        stats.push(PairStats { pair, reference: r, generated: g, expected_reference: er, expected_generated: eg });
    }
    let d = if diffs.is_empty() { f64::NAN } else { diffs.iter().sum::<f64>() / diffs.len() as f64 };
    (d, stats)
}

/// Yaw angles (radians) of the objects of `class` in `scenes`.
pub fn angles_of(scenes: &[Scene], class: &str) -> Vec<f64> {
    scenes.iter().flat_map(|s| &s.objects).filter(|o| o.class == class).map(|o| o.yaw as f64).collect()
}

/// Distance (m) within which an object's back counts as against a wall.
pub const WALL_DISTANCE_M: f64 = 0.10;
/// Share of the data's instances a class needs against a wall to be a wall class.
pub const WALL_CLASS_SHARE: f64 = 0.80;
/// Largest angle (degrees) between a chair's front and the direction to its table.
pub const FACING_DEGREES: f64 = 30.0;
/// Chairs that are pulled up to a table (lounge seating — armchairs, lounge chairs — is not).
pub const CHAIR_CLASSES: [&str; 4] = ["chair", "chinese_chair", "dining_chair", "dressing_chair"];
/// What those chairs are pulled up to.
pub const TABLE_CLASSES: [&str; 4] = ["desk", "dining_table", "dressing_table", "table"];

/// How far (m) an object's back may stand behind the wall (outside the floor) and
/// still count as against it: a tolerance for points on the outline, not a license to
/// stand in the wall.
pub const WALL_BEHIND_TOL_M: f64 = 0.01;

/// The signed distance (m) from the midpoint of `o`'s back edge (local −z) to the
/// floor outline `edges`: positive on the floor, negative behind the wall.
pub fn signed_back_gap(
    o: &crate::scene::SceneObject,
    floor: &crate::scene::FloorPlan,
    edges: &[(glam::DVec2, glam::DVec2)],
) -> f64 {
    let fp = o.footprint();
    let back = fp.center - fp.axis_z() * fp.half.y;
    let d =
        edges.iter().map(|(a, b)| crate::geometry::point_segment_distance(back, *a, *b)).fold(f64::INFINITY, f64::min);
    if floor.contains(back) {
        d
    } else {
        -d
    }
}

/// True when the midpoint of `o`'s back edge (local −z) lies on the floor within
/// [`WALL_DISTANCE_M`] of its outline (or at most [`WALL_BEHIND_TOL_M`] behind it):
/// a piece whose back is through the wall does not stand against it.
pub fn back_to_wall(
    o: &crate::scene::SceneObject,
    floor: &crate::scene::FloorPlan,
    edges: &[(glam::DVec2, glam::DVec2)],
) -> bool {
    against_wall(signed_back_gap(o, floor, edges))
}

/// True when a signed back gap ([`signed_back_gap`], m) stands against the wall: on the
/// floor within [`WALL_DISTANCE_M`], or at most [`WALL_BEHIND_TOL_M`] behind it.
pub fn against_wall(gap: f64) -> bool {
    (-WALL_BEHIND_TOL_M..=WALL_DISTANCE_M).contains(&gap)
}

/// True when `against` of a class's `n` instances stand against a wall in at least
/// [`WALL_CLASS_SHARE`] of cases: a wall class.
fn is_wall_class(n: usize, against: usize) -> bool {
    n > 0 && against as f64 / n as f64 >= WALL_CLASS_SHARE
}

/// Per class: instances and how many stand with their back to a wall.
pub fn wall_counts(scenes: &[Scene]) -> BTreeMap<String, (usize, usize)> {
    let mut m: BTreeMap<String, (usize, usize)> = BTreeMap::new();
    for s in scenes {
        let edges = s.floor.boundary_edges();
        for o in &s.objects {
            let e = m.entry(o.class.clone()).or_default();
            e.0 += 1;
            e.1 += usize::from(back_to_wall(o, &s.floor, &edges));
        }
    }
    m
}

/// The wall classes of `scenes` (those whose instances stand with their back to a
/// wall, [`back_to_wall`], in at least [`WALL_CLASS_SHARE`] of cases) with the median
/// gap (m) between the back and the wall over the instances that do: where the data
/// puts those pieces. A model card keeps it (`walls`) for the sampler's wall snap.
pub fn wall_gaps(scenes: &[Scene]) -> BTreeMap<String, f32> {
    let mut gaps: BTreeMap<String, (usize, Vec<f64>)> = BTreeMap::new();
    for s in scenes {
        let edges = s.floor.boundary_edges();
        for o in &s.objects {
            let e = gaps.entry(o.class.clone()).or_default();
            e.0 += 1;
            let g = signed_back_gap(o, &s.floor, &edges);
            if against_wall(g) {
                e.1.push(g);
            }
        }
    }
    gaps.into_iter()
        .filter(|(_, (n, against))| is_wall_class(*n, against.len()))
        .filter_map(|(class, (_, against))| quantile(&against, 0.5).map(|g| (class, g as f32)))
        .collect()
}

/// One wall class: the share of its instances with the back to a wall.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct WallRow {
    /// The wall class's name.
    pub class: String,
    /// Share of its reference instances with the back within [`WALL_DISTANCE_M`] of a
    /// wall, in `[WALL_CLASS_SHARE, 1]`.
    pub reference: f64,
    /// The same share over the generated instances; `None` when the generated rooms
    /// hold no instance.
    pub generated: Option<f64>,
    /// Instances of the class in the generated rooms.
    pub generated_count: usize,
}

/// Wall adherence: for every class whose reference instances stand with their back
/// within [`WALL_DISTANCE_M`] of a wall in at least [`WALL_CLASS_SHARE`] of cases,
/// the generated share beside the reference share (floor-conditioned rooms: the floor
/// is the room's).
pub fn wall_adherence(generated: &[Scene], reference: &[Scene]) -> Vec<WallRow> {
    let (g, r) = (wall_counts(generated), wall_counts(reference));
    r.into_iter()
        .filter(|(_, (n, w))| is_wall_class(*n, *w))
        .map(|(class, (n, w))| {
            let (gn, gw) = g.get(&class).copied().unwrap_or((0, 0));
            WallRow {
                reference: w as f64 / n as f64,
                generated: (gn > 0).then(|| gw as f64 / gn as f64),
                generated_count: gn,
                class,
            }
        })
        .collect()
}

/// Facing: the share of chairs ([`CHAIR_CLASSES`]) in rooms with a table
/// ([`TABLE_CLASSES`]) whose front points within [`FACING_DEGREES`] of the centre of
/// their nearest table; `None` when there is no such chair.
pub fn facing_share(scenes: &[Scene]) -> Option<f64> {
    let (mut n, mut ok) = (0usize, 0usize);
    for s in scenes {
        let tables: Vec<glam::DVec2> = s
            .objects
            .iter()
            .filter(|o| TABLE_CLASSES.contains(&o.class.as_str()))
            .map(|o| o.footprint().center)
            .collect();
        if tables.is_empty() {
            continue;
        }
        for o in s.objects.iter().filter(|o| CHAIR_CLASSES.contains(&o.class.as_str())) {
            let fp = o.footprint();
            let Some(t) = tables.iter().min_by(|a, b| a.distance(fp.center).total_cmp(&b.distance(fp.center))) else {
                continue;
            };
            let to = *t - fp.center;
            n += 1;
            if to.length() > 1e-9 && fp.axis_z().angle_to(to).abs().to_degrees() <= FACING_DEGREES {
                ok += 1;
            }
        }
    }
    (n > 0).then(|| ok as f64 / n as f64)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{FloorPlan, SceneObject};
    use glam::DVec2;

    fn obj(class: &str, x: f32, z: f32, hx: f32, hz: f32) -> SceneObject {
        SceneObject {
            class: class.into(),
            size: [hx, 0.4, hz],
            position: [x, 0.4, z],
            yaw: 0.0,
            feature: [0.0; 32],
            model_id: None,
        }
    }

    fn room(id: &str, objects: Vec<SceneObject>) -> Scene {
        Scene {
            id: id.into(),
            room_type: RoomType::Bedroom,
            floor: FloorPlan::rectangle(DVec2::splat(-2.0), DVec2::splat(2.0)),
            doors: vec![],
            ceiling_height: crate::scene::DEFAULT_CEILING_M,
            objects,
            feature_source: Default::default(),
            split: None,
        }
    }

    #[test]
    fn collision_and_out_of_floor_shares() {
        let a = room("a", vec![obj("double_bed", 0.0, 0.0, 1.0, 1.0), obj("nightstand", 0.9, 0.0, 0.3, 0.3)]);
        let b = room("b", vec![obj("double_bed", 0.0, 0.0, 1.0, 1.0), obj("wardrobe", 1.8, 1.8, 0.5, 0.3)]);
        let c = collisions(&[a.clone(), b.clone()]);
        assert_eq!(c.col_obj, 0.5);
        assert_eq!(c.col_scene, 0.5);
        assert_eq!(c.colliding, vec![vec![0, 1], vec![]]);
        // The nightstand (x in [0.6, 1.2]) sits 0.4 m inside the bed (x ≤ 1).
        assert_eq!(c.depths_m.len(), 1);
        assert!((c.depths_m[0] - 0.4).abs() < 1e-6, "{:?}", c.depths_m);
        assert_eq!(quantile(&[3.0, 1.0, 2.0, 4.0, 5.0], 0.5), Some(3.0));
        assert_eq!(quantile(&[3.0, 1.0, 2.0, 4.0, 5.0], 0.9), Some(5.0));
        assert_eq!(quantile(&[], 0.5), None);
        let (r, per) = out_of_floor(&[a, b]);
        assert_eq!(r, 0.25);
        assert_eq!(per, vec![vec![], vec![1]]);
        // A lamp over a bed does not collide (no vertical overlap).
        let mut lamp = obj("pendant_lamp", 0.0, 0.0, 0.3, 0.3);
        lamp.position[1] = 2.4;
        lamp.size[1] = 0.2;
        assert_eq!(collisions(&[room("l", vec![obj("double_bed", 0.0, 0.0, 1.0, 1.0), lamp])]).col_obj, 0.0);
    }

    #[test]
    fn doors_blocked_by_pieces_in_their_clearance() {
        // A door in the middle of the −z wall (x −2..2): its clearance x −0.55..0.55,
        // z −2..−1. Room a: a wardrobe in it; b: the wardrobe beside it and a pendant
        // lamp over it; c: no door (not counted).
        let door = crate::scene::Door { center: [0.0, -2.0], width: 0.9, inward: [0.0, 1.0] };
        let mut a = room("a", vec![obj("wardrobe", 0.2, -1.7, 0.5, 0.3)]);
        a.doors.push(door.clone());
        let mut lamp = obj("pendant_lamp", 0.0, -1.5, 0.3, 0.3);
        lamp.position[1] = 2.4;
        lamp.size[1] = 0.2;
        let mut b = room("b", vec![obj("wardrobe", 1.2, -1.7, 0.5, 0.3), lamp]);
        b.doors.push(door);
        let c = room("c", vec![obj("wardrobe", 0.2, -1.7, 0.5, 0.3)]);
        assert_eq!(doors_blocked(&[a.clone(), b.clone(), c.clone()]), Some(0.5));
        assert_eq!(doors_blocked(&[b]), Some(0.0));
        assert_eq!(doors_blocked(&[c]), None);
    }

    #[test]
    fn colliding_pairs_by_class_pair() {
        let a = room("a", vec![obj("double_bed", 0.0, 0.0, 1.0, 1.0), obj("nightstand", 0.9, 0.0, 0.3, 0.3)]);
        let b = room(
            "b",
            vec![
                obj("nightstand", 1.1, 0.5, 0.3, 0.3),
                obj("double_bed", 0.0, 0.0, 1.0, 1.0),
                obj("wardrobe", -0.9, 0.0, 0.5, 0.3),
            ],
        );
        let c = collisions(&[a, b]);
        assert_eq!(c.depths_m.len(), 3);
        let rows: Vec<(&str, &str, usize)> =
            c.by_class_pair.iter().map(|r| (r.a.as_str(), r.b.as_str(), r.pairs)).collect();
        // The names in alphabetical order, whatever the object order; the most frequent first.
        assert_eq!(rows, vec![("double_bed", "nightstand", 2), ("double_bed", "wardrobe", 1)]);
        assert!((c.by_class_pair[0].share - 2.0 / 3.0).abs() < 1e-12);
        // Depths 0.4 (room a) and 0.2 (room b, x in [0.8, 1.4]): nearest-rank median 0.4.
        assert!((c.by_class_pair[0].depth_median_m - 0.4).abs() < 1e-6, "{:?}", c.by_class_pair);
        assert!(collisions(&[]).by_class_pair.is_empty());
    }

    #[test]
    fn contacts_compare_nearest_gaps_with_the_data() {
        // The data: a nightstand 5 cm beside the bed, a wardrobe 1.5 m away, a lamp over
        // the bed (no shared height: not a neighbour).
        let mut lamp = obj("pendant_lamp", 0.0, 0.0, 0.3, 0.3);
        lamp.position[1] = 2.4;
        lamp.size[1] = 0.2;
        let data: Vec<Scene> = (0..25)
            .map(|k| {
                room(
                    &format!("d{k}"),
                    vec![
                        obj("double_bed", 0.0, 0.0, 1.0, 1.0),
                        obj("nightstand", 1.35, 0.0, 0.3, 0.3),
                        obj("wardrobe", -3.0, 0.0, 0.5, 0.3),
                        lamp.clone(),
                    ],
                )
            })
            .collect();
        // Generated: the nightstand inside the bed's edge in 10 rooms (x in [0.2, 0.8]: the
        // parting move is 0.8 m), 0.25 m off in 10.
        let generated: Vec<Scene> = (0..20)
            .map(|k| {
                let x = if k < 10 { 0.5 } else { 1.55 };
                room(&format!("g{k}"), vec![obj("double_bed", 0.0, 0.0, 1.0, 1.0), obj("nightstand", x, 0.0, 0.3, 0.3)])
            })
            .collect();
        let rows = contacts(&generated, &data);
        let names: Vec<(&str, &str)> = rows.iter().map(|r| (r.class.as_str(), r.neighbour.as_str())).collect();
        // The bed-nightstand contact once (a tie: alphabetical first); the wardrobe
        // (1.5 m) and the lamp are not contacts.
        assert_eq!(names, vec![("double_bed", "nightstand")]);
        let r = &rows[0];
        assert_eq!(r.reference.n, 25);
        assert!((r.reference.median - 0.05).abs() < 1e-6 && r.reference.iqr().abs() < 1e-9);
        assert_eq!(r.reference.overlapping, 0.0);
        let g = r.generated.as_ref().expect("generated nightstands");
        assert_eq!(g.n, 20);
        assert!((g.p5 + 0.8).abs() < 1e-6, "{g:?}");
        assert!((g.p95 - 0.25).abs() < 1e-6, "{g:?}");
        assert_eq!(g.overlapping, 0.5);
        // No generated neighbour: None; fewer than CONTACT_MIN_COUNT data objects: no row.
        assert!(contacts(&[room("e", vec![obj("double_bed", 0.0, 0.0, 1.0, 1.0)])], &data)[0].generated.is_none());
        assert!(contacts(&generated, &data[..CONTACT_MIN_COUNT - 1]).is_empty());
        // Two nightstands per bed: the nightstands' direction has more objects and stays.
        let mut two = data.clone();
        for r in &mut two {
            r.objects.push(obj("nightstand", -1.35, 0.0, 0.3, 0.3));
        }
        let names: Vec<(String, String)> =
            contacts(&generated, &two).into_iter().map(|r| (r.class, r.neighbour)).collect();
        assert_eq!(names, vec![("nightstand".to_string(), "double_bed".to_string())]);
    }

    #[test]
    fn kl_and_kde_match_reference_values() {
        // scipy.stats.entropy([0.5, 0.3, 0.2], [0.4, 0.4, 0.2]) = 0.025267153921570557.
        let kl = kl_divergence(&[5.0, 3.0, 2.0], &[4.0, 4.0, 2.0]);
        assert!((kl - 0.025267153921570557).abs() < 1e-6, "{kl}");
        assert_eq!(kl_divergence(&[1.0, 2.0], &[1.0, 2.0]), 0.0);
        // scipy.stats.gaussian_kde([0.1, 0.4, 0.45, 0.9]): factor 0.757858283255199,
        // bandwidth 0.25016020693069735 (factor × std with ddof 1), pdf(0.5) =
        // 0.98093752 (scipy 1.x in the project venv).
        let k = Kde::new(vec![0.1, 0.4, 0.45, 0.9]);
        assert!((k.bandwidth - 0.25016020693069735).abs() < 1e-9, "{}", k.bandwidth);
        let p = k.pdf(0.5);
        assert!((p - 0.98093752).abs() < 1e-7, "{p}");
        // Far from the support edges, the KDE mean is the sample mean.
        let k = Kde::new(vec![1.0, 1.2, 1.4]);
        assert!((k.expectation(0.0, DISTANCE_MAX) - 1.2).abs() < 1e-3);
    }

    #[test]
    fn frequent_pairs_and_d_obj() {
        let mk = |id: &str, d: f32| {
            room(
                id,
                vec![
                    obj("double_bed", 0.0, 0.0, 0.5, 0.5),
                    obj("nightstand", -d, 0.0, 0.2, 0.2),
                    obj("nightstand", d, 0.0, 0.2, 0.2),
                ],
            )
        };
        let reference =
            vec![mk("r0", 1.0), mk("r1", 1.1), mk("r2", 1.2), room("r3", vec![obj("wardrobe", 0.0, 0.0, 0.5, 0.3)])];
        let pairs = frequent_pairs(&reference, RoomType::Bedroom);
        assert_eq!(pairs, vec![("double_bed".into(), "nightstand".into()), ("nightstand".into(), "nightstand".into())]);
        let (same, _) = d_obj(&reference, &reference, RoomType::Bedroom);
        assert!(same.abs() < 1e-12);
        let wider = vec![mk("g0", 1.5), mk("g1", 1.6)];
        let (d, stats) = d_obj(&wider, &reference, RoomType::Bedroom);
        assert!(d > 0.1, "{d}");
        assert!(stats.iter().all(|s| s.expected_generated > s.expected_reference));
        // A generated set without nightstands scores the worst case for both pairs.
        let (worst, _) =
            d_obj(&[room("g", vec![obj("double_bed", 0.0, 0.0, 0.5, 0.5)])], &reference, RoomType::Bedroom);
        assert!((worst - DISTANCE_MAX).abs() < 1e-12);
    }

    #[test]
    fn wall_adherence_and_facing_follow_their_definitions() {
        use crate::scene::{FeatureSource, FloorPlan, SceneObject};
        use glam::DVec2;
        let obj = |class: &str, x: f32, z: f32, yaw: f32| SceneObject::on_floor(class, x, z, [0.5, 0.5, 0.3], yaw);
        let room = |objects| Scene {
            id: "r".into(),
            room_type: RoomType::DiningRoom,
            floor: FloorPlan::rectangle(DVec2::splat(-2.0), DVec2::splat(2.0)),
            doors: Vec::new(),
            ceiling_height: crate::scene::DEFAULT_CEILING_M,
            objects,
            feature_source: FeatureSource::Zero,
            split: None,
        };
        // Back 5 cm from the z = −2 wall (front +z), one 50 cm away, one with its back
        // 5 cm through the wall (as close to it, but behind it: not against it), one
        // with its back on the outline (within the tolerance).
        let against = obj("wardrobe", 0.0, -1.65, 0.0);
        let away = obj("wardrobe", 0.0, -1.2, 0.0);
        let through = obj("wardrobe", 0.0, -1.75, 0.0);
        let on = obj("wardrobe", 0.0, -1.7, 0.0);
        let data = vec![room(vec![against.clone()]), room(vec![against.clone(), obj("wine_cabinet", 0.0, 0.0, 0.0)])];
        let rows = wall_adherence(&[room(vec![against.clone(), away.clone(), through.clone(), on])], &data);
        assert_eq!(rows.len(), 1, "{rows:?}");
        assert_eq!((rows[0].class.as_str(), rows[0].reference, rows[0].generated), ("wardrobe", 1.0, Some(0.5)));
        // The same wall class with its data gap; the wine cabinet mid-room is none.
        let gaps = wall_gaps(&data);
        assert_eq!(gaps.keys().collect::<Vec<_>>(), vec!["wardrobe"]);
        assert!((gaps["wardrobe"] - 0.05).abs() < 1e-6, "{gaps:?}");
        assert!(wall_gaps(&[room(vec![away.clone()])]).is_empty());
        let r = room(Vec::new());
        let edges = r.floor.boundary_edges();
        for (o, want) in [(&against, 0.05), (&away, 0.5), (&through, -0.05)] {
            assert!((signed_back_gap(o, &r.floor, &edges) - want).abs() < 1e-6, "{o:?}");
        }
        // A chair south of its table facing it (+z), one facing away, one at 25°.
        let table = obj("dining_table", 0.0, 0.0, 0.0);
        let s = room(vec![
            table,
            obj("dining_chair", 0.0, -1.0, 0.0),
            obj("dining_chair", 0.0, 1.0, 0.0),
            obj("dining_chair", -1.0, 0.0, 25f32.to_radians() + std::f32::consts::FRAC_PI_2),
        ]);
        assert_eq!(facing_share(std::slice::from_ref(&s)), Some(2.0 / 3.0));
        assert_eq!(facing_share(&[room(vec![obj("dining_chair", 0.0, 0.0, 0.0)])]), None);
    }
}
