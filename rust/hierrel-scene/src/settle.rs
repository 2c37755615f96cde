//! The final settle step after sampling: the smallest translations (and, where that
//! is what helps, a snap of a near-axis angle to the axis) that leave a room with no
//! collision, every object on the floor and every door's clearance free.
//!
//! The rules are exactly the metrics' ([`crate::metrics`]): two objects are in
//! conflict when [`SceneObject::collides`] says so at [`COLLISION_TOL`] (footprints
//! overlapping by more than 1e-4 m² *and* vertical extents by more than 1e-4 m, so a
//! pendant lamp above a bed is left where it is); an object is out when more than
//! [`SETTLE_OUT_TOL`] m² of its footprint lies off the floor; an object below
//! [`DOOR_HEIGHT_M`] may not overlap a door's clearance zone
//! ([`Door::clearance_zone`](crate::scene::Door::clearance_zone)).
//!
//! Each iteration visits every conflict and, for the objects it involves, tries a
//! small set of candidate moves — along each of the separating-axis directions of a
//! colliding pair (split between two movable objects, or taken by one of them), along
//! the inward normal of each wall the footprint crosses (and the sum of two such
//! pushes, for corners), out of a door zone, and the snap of a near-axis yaw — and
//! keeps the one that lowers the room's conflict energy most per metre moved
//! (energy: overlap + door-zone areas + [`FLOOR_ENERGY_WEIGHT`] × out-of-floor area,
//! m², of the objects moved). On a floor, a move that takes a piece off the wall its
//! back stood against when the step began ([`metrics::back_to_wall`](crate::metrics::back_to_wall))
//! counts [`WALL_KEEP_WEIGHT`] m² against it in that choice: a nightstand slides
//! along its wall out of the bed rather than out into the room.
//! Fixed objects (kept objects of completion) never move. The loop is bounded by
//! [`SettleOptions::max_iterations`] and stops early when an iteration changes
//! nothing, so a room that cannot be resolved (more furniture than floor) is settled
//! as far as it goes and reported, never looped on.

use crate::geometry::{box_intersection_area, square_yaw_within, OrientedBox};
use crate::metrics::COLLISION_TOL;
use crate::scene::{Scene, SceneObject};
use glam::DVec2;
use serde::{Deserialize, Serialize};

/// Out-of-floor area (m²) below which a footprint counts as on the floor.
pub const SETTLE_OUT_TOL: f64 = 1e-4;
/// Objects whose bottom is below this height (m) must keep out of door clearances.
pub const DOOR_HEIGHT_M: f64 = 2.0;
/// Weight of a square metre of footprint off the floor in the conflict energy, against
/// 1 for a square metre of overlap or of door clearance: standing on the floor comes
/// first, so no move trades a door zone or a collision for a piece through a wall. (At
/// equal weights the settle step slid a 2 m TV stand off its wall's end to clear the
/// door beside it: 0.47 m through the wall; R_out 0.012 on bedroom floors by default.)
pub const FLOOR_ENERGY_WEIGHT: f64 = 10.0;

/// What taking a piece off the wall its back stood against costs in the choice of a
/// move, in m² of conflict energy left: between two moves that clear a conflict, the
/// one that keeps wall pieces on their walls wins even when it is longer, but no
/// collision, door zone or piece off the floor is kept to spare a wall contact that
/// is worth more than this. (Without it the default sampling took a tenth of the wall
/// pieces the wall snap had stood on their walls off them: docs/results.md.)
pub const WALL_KEEP_WEIGHT: f64 = 0.01;

/// How the settle step works.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct SettleOptions {
    /// Upper bound on the passes over all conflicts.
    pub max_iterations: usize,
    /// Gap left between separated footprints, and between a footprint and a wall (m).
    pub margin_m: f64,
    /// Near-axis yaws within this many degrees of a multiple of 90° may be snapped.
    pub snap_degrees: f64,
    /// Keep footprints on the floor (floor-conditioned rooms; an unconditional room's
    /// floor is drawn around its objects afterwards).
    pub keep_on_floor: bool,
    /// Keep door clearances free.
    pub keep_doors_free: bool,
    /// Snap every near-axis yaw (within `snap_degrees`) to the axis before resolving
    /// conflicts, where that adds no conflict. Off by default: only the objects of a
    /// conflict are snapped, and only when that is the move that helps. (94–99 % of
    /// the data's objects stand square; on 1000 bedrooms squaring up takes FID from
    /// 11.9 to 6.9 and SCA from 0.93 to 0.88, but on dining rooms FID rises from 10.0
    /// to 16.5 while SCA falls, so it is an option: docs/results.md.)
    pub square_up: bool,
}

impl Default for SettleOptions {
    fn default() -> Self {
        Self {
            max_iterations: 40,
            margin_m: 0.002,
            snap_degrees: 10.0,
            keep_on_floor: true,
            keep_doors_free: true,
            square_up: false,
        }
    }
}

/// What the settle step did to one room.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SettleReport {
    /// Ground-plane distance each object moved (m), in object order.
    pub moved_m: Vec<f64>,
    /// Objects whose yaw was snapped to the nearest multiple of 90°.
    pub snapped: Vec<usize>,
    /// Mean of `moved_m`, metres (0 for an empty room).
    pub mean_moved_m: f64,
    /// Largest of `moved_m`, metres (0 for an empty room).
    pub max_moved_m: f64,
    /// Passes made.
    pub iterations: usize,
    /// Colliding pairs left ([`SceneObject::collides`] at [`COLLISION_TOL`]).
    pub collisions_left: usize,
    /// Objects left with more than [`SETTLE_OUT_TOL`] m² of footprint off the floor
    /// (0 when `keep_on_floor` is off).
    pub outside_left: usize,
    /// Objects below [`DOOR_HEIGHT_M`] left overlapping door clearance zones by more
    /// than [`COLLISION_TOL`] m² (0 when `keep_doors_free` is off).
    pub door_left: usize,
}

impl SettleReport {
    /// True when no conflict is left.
    pub fn resolved(&self) -> bool {
        self.collisions_left == 0 && self.outside_left == 0 && self.door_left == 0
    }
}

/// The settle step's displacement over many rooms (the head of `settle.json`, and
/// `settle` in `hierrel eval`'s metrics).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SettleSummary {
    /// Mean ground-plane move over all objects of all rooms, metres (0 for none).
    pub mean_moved_m: f64,
    /// Largest ground-plane move of any object of any room, metres (0 for none).
    pub max_moved_m: f64,
    /// Rooms the settle step could not clear of every conflict.
    pub unresolved_rooms: usize,
}

impl SettleSummary {
    /// The summary of many rooms' reports; every object weighs the same in the mean.
    pub fn of(reports: &[SettleReport]) -> Self {
        let moved = || reports.iter().flat_map(|r| r.moved_m.iter().copied());
        Self {
            mean_moved_m: moved().sum::<f64>() / moved().count().max(1) as f64,
            max_moved_m: moved().fold(0.0, f64::max),
            unresolved_rooms: reports.iter().filter(|r| !r.resolved()).count(),
        }
    }
}

struct Ctx<'a> {
    scene_floor: &'a crate::scene::FloorPlan,
    edges: Vec<(DVec2, DVec2)>,
    zones: Vec<OrientedBox>,
    opts: &'a SettleOptions,
}

/// Footprint overlap (m²) of two objects under the collision rule, else 0.
fn pair_overlap(a: &SceneObject, b: &SceneObject) -> f64 {
    let (a0, a1) = a.vertical_range();
    let (b0, b1) = b.vertical_range();
    if a1.min(b1) - a0.max(b0) <= COLLISION_TOL {
        return 0.0;
    }
    box_intersection_area(&a.footprint(), &b.footprint())
}

impl Ctx<'_> {
    fn outside(&self, o: &SceneObject) -> f64 {
        if !self.opts.keep_on_floor {
            return 0.0;
        }
        let fp = o.footprint();
        fp.area() * (1.0 - self.scene_floor.inside_fraction(&fp))
    }

    fn door(&self, o: &SceneObject) -> f64 {
        if !self.opts.keep_doors_free {
            return 0.0;
        }
        crate::metrics::door_zone_overlap(o, &self.zones)
    }

    /// The conflict energy (m², the floor's weighted by [`FLOOR_ENERGY_WEIGHT`]) that
    /// object `i` takes part in.
    fn energy(&self, objs: &[SceneObject], i: usize) -> f64 {
        let o = &objs[i];
        let pairs: f64 = objs.iter().enumerate().filter(|(j, _)| *j != i).map(|(_, p)| pair_overlap(o, p)).sum();
        pairs + FLOOR_ENERGY_WEIGHT * self.outside(o) + self.door(o)
    }

    fn in_conflict(&self, objs: &[SceneObject], i: usize) -> bool {
        let o = &objs[i];
        objs.iter().enumerate().any(|(j, p)| j != i && o.collides(p, COLLISION_TOL))
            || self.outside(o) > SETTLE_OUT_TOL
            || self.door(o) > COLLISION_TOL
    }

    /// Pushes that take `o` back over the walls it crosses: per boundary edge whose
    /// outer side holds a corner (within the edge's extent), the inward normal times
    /// the corner's depth plus the margin; and the sums of two such pushes.
    fn wall_pushes(&self, o: &SceneObject) -> Vec<DVec2> {
        if !self.opts.keep_on_floor {
            return Vec::new();
        }
        let corners = o.footprint().corners();
        let mut single = Vec::new();
        for (a, b) in &self.edges {
            let d = *b - *a;
            let len = d.length();
            if len <= 1e-9 {
                continue;
            }
            let dir = d / len;
            let inward = DVec2::new(-dir.y, dir.x);
            // The footprint's extent along the edge must meet the segment.
            let (mut lo, mut hi, mut depth) = (f64::INFINITY, f64::NEG_INFINITY, 0.0f64);
            for c in corners {
                let u = (c - *a).dot(dir);
                lo = lo.min(u);
                hi = hi.max(u);
                depth = depth.max(-(c - *a).dot(inward));
            }
            if depth <= 1e-9 || hi < 0.0 || lo > len {
                continue;
            }
            single.push(inward * (depth + self.opts.margin_m));
        }
        let mut out = single.clone();
        for i in 0..single.len() {
            for j in i + 1..single.len() {
                if single[i].normalize().dot(single[j].normalize()).abs() < 0.9 {
                    out.push(single[i] + single[j]);
                }
            }
        }
        out
    }
}

/// Separating-axis pushes of `b` away from `a`: per axis of either box, the
/// direction (from `a` towards `b`) and the overlap along it plus `margin`.
fn sat_pushes(a: &OrientedBox, b: &OrientedBox, margin: f64) -> Vec<DVec2> {
    let axes = [a.axis_x(), a.axis_z(), b.axis_x(), b.axis_z()];
    let delta = b.center - a.center;
    let mut out = Vec::with_capacity(4);
    for u in axes {
        let along = delta.dot(u);
        let overlap = a.half_extent_along(u) + b.half_extent_along(u) - along.abs();
        if overlap <= 0.0 {
            return Vec::new();
        }
        let sign = if along >= 0.0 { 1.0 } else { -1.0 };
        out.push(u * sign * (overlap + margin));
    }
    out
}

/// Pushes of `b` out of a door's clearance zone `zone`: per axis of either box, both
/// ways (the far way past the zone's other side too: a piece across a door slides to
/// whichever side of it has room, not only the nearer).
fn zone_pushes(zone: &OrientedBox, b: &OrientedBox, margin: f64) -> Vec<DVec2> {
    let near = sat_pushes(zone, b, margin);
    let far: Vec<DVec2> = near
        .iter()
        .map(|p| {
            let u = p.normalize_or_zero();
            -u * (zone.half_extent_along(u) + b.half_extent_along(u) + (b.center - zone.center).dot(u) + margin)
        })
        .collect();
    near.into_iter().chain(far).collect()
}

fn shift(o: &mut SceneObject, t: DVec2) {
    o.position[0] = (o.position[0] as f64 + t.x) as f32;
    o.position[2] = (o.position[2] as f64 + t.y) as f32;
}

/// One candidate: per moved object, its translation and (optionally) new yaw.
type Candidate = Vec<(usize, DVec2, Option<f32>)>;

/// Settles `scene` in place; `fixed[i]` objects never move (missing entries count as
/// movable). Returns what moved and what is left.
pub fn settle(scene: &mut Scene, fixed: &[bool], opts: &SettleOptions) -> SettleReport {
    let start: Vec<DVec2> =
        scene.objects.iter().map(|o| DVec2::new(o.position[0] as f64, o.position[2] as f64)).collect();
    let floor = scene.floor.clone();
    let ctx = Ctx {
        scene_floor: &floor,
        edges: floor.boundary_edges_ccw(),
        zones: scene.doors.iter().map(|d| d.clearance_zone()).collect(),
        opts,
    };
    let n = scene.objects.len();
    let movable = |i: usize| !fixed.get(i).copied().unwrap_or(false);
    // The pieces whose backs stand against a wall as the step begins (on a floor).
    let on_wall = |o: &SceneObject| crate::metrics::back_to_wall(o, &floor, &ctx.edges);
    let held: Vec<bool> = scene.objects.iter().map(|o| opts.keep_on_floor && on_wall(o)).collect();
    let snap_tol = opts.snap_degrees.to_radians();
    let mut snapped = Vec::new();
    let mut iterations = 0;
    let objs = &mut scene.objects;
    if opts.square_up {
        // Near-axis yaws to the axis first, wherever that adds no conflict energy: the
        // data's furniture stands square to the walls (94–99 % of the synthetic rooms'
        // objects), the network's drifts a few degrees.
        for i in (0..n).filter(|i| movable(*i)) {
            let Some(axis) = square_yaw_within(objs[i].yaw as f64, snap_tol) else {
                continue;
            };
            let before = ctx.energy(objs, i);
            let old = objs[i].yaw;
            objs[i].yaw = axis as f32;
            if ctx.energy(objs, i) > before + 1e-9 {
                objs[i].yaw = old;
            } else {
                snapped.push(i);
            }
        }
    }
    for _ in 0..opts.max_iterations {
        iterations += 1;
        let mut changed = false;
        for i in 0..n {
            if !movable(i) || !ctx.in_conflict(objs, i) {
                continue;
            }
            let mut cands: Vec<Candidate> = Vec::new();
            let fp = objs[i].footprint();
            for j in 0..n {
                if j == i || !objs[i].collides(&objs[j], COLLISION_TOL) {
                    continue;
                }
                for push in sat_pushes(&objs[j].footprint(), &fp, opts.margin_m) {
                    cands.push(vec![(i, push, None)]);
                    if movable(j) {
                        cands.push(vec![(i, push * 0.5, None), (j, -push * 0.5, None)]);
                        cands.push(vec![(j, -push, None)]);
                    }
                }
            }
            for push in ctx.wall_pushes(&objs[i]) {
                cands.push(vec![(i, push, None)]);
            }
            if ctx.opts.keep_doors_free && objs[i].vertical_range().0 < DOOR_HEIGHT_M {
                for z in &ctx.zones {
                    for push in zone_pushes(z, &fp, opts.margin_m) {
                        cands.push(vec![(i, push, None)]);
                    }
                }
            }
            if let Some(axis) = square_yaw_within(objs[i].yaw as f64, snap_tol) {
                let more: Vec<Candidate> = cands
                    .iter()
                    .filter(|c| c.len() == 1)
                    .map(|c| vec![(i, c[0].1, Some(axis as f32))])
                    .chain(std::iter::once(vec![(i, DVec2::ZERO, Some(axis as f32))]))
                    .collect();
                cands.extend(more);
            }
            // Chains: a move of `i` that runs into a movable neighbour, with that
            // neighbour pushed clear of `i`'s new place (a wardrobe pushed back over the
            // wall shoves the nightstand beside it along).
            let mut chains: Vec<Candidate> = Vec::new();
            for c in cands.iter().filter(|c| c.len() == 1) {
                let (k, t, y) = c[0];
                let mut moved = objs[k].clone();
                shift(&mut moved, t);
                if let Some(y) = y {
                    moved.yaw = y;
                }
                let fp = moved.footprint();
                let mut second: Vec<DVec2> = ctx.wall_pushes(&moved);
                for j in (0..n).filter(|j| *j != k) {
                    if moved.collides(&objs[j], COLLISION_TOL) {
                        let jp = objs[j].footprint();
                        if movable(j) {
                            for push in sat_pushes(&fp, &jp, opts.margin_m) {
                                chains.push(vec![(k, t, y), (j, push, None)]);
                            }
                        }
                        second.extend(sat_pushes(&jp, &fp, opts.margin_m));
                    }
                }
                if ctx.opts.keep_doors_free && moved.vertical_range().0 < DOOR_HEIGHT_M {
                    for z in &ctx.zones {
                        second.extend(zone_pushes(z, &fp, opts.margin_m));
                    }
                }
                // Slides: the same object on, out of what the first move ran it into
                // (up from a wall and then along it, clear of a door zone).
                for t2 in second {
                    chains.push(vec![(k, t + t2, y)]);
                }
            }
            cands.extend(chains);
            // Score: energy after the move of the objects it moves; ties and near-ties
            // go to the shorter move.
            let involved = |c: &Candidate| -> Vec<usize> {
                let mut v: Vec<usize> = c.iter().map(|m| m.0).collect();
                v.sort_unstable();
                v.dedup();
                v
            };
            let before_of =
                |objs: &[SceneObject], c: &Candidate| -> f64 { involved(c).iter().map(|k| ctx.energy(objs, *k)).sum() };
            let mut best: Option<(f64, Candidate)> = None;
            for c in cands {
                let before = before_of(objs, &c);
                let saved: Vec<SceneObject> = c.iter().map(|m| objs[m.0].clone()).collect();
                for (k, t, y) in &c {
                    shift(&mut objs[*k], *t);
                    if let Some(y) = y {
                        objs[*k].yaw = *y;
                    }
                }
                let after = before_of(objs, &c);
                let off_wall = involved(&c).iter().filter(|k| held[**k] && !on_wall(&objs[**k])).count();
                for (m, s) in c.iter().zip(saved) {
                    objs[m.0] = s;
                }
                let dist: f64 = c.iter().map(|m| m.1.length()).sum();
                if after >= before - 1e-9 {
                    continue;
                }
                // Energy left dominates; among moves that clear the conflict equally
                // well, the one that keeps wall pieces on their walls, then the shortest.
                let score = after + WALL_KEEP_WEIGHT * off_wall as f64 + 1e-3 * dist;
                if best.as_ref().map(|b| score < b.0).unwrap_or(true) {
                    best = Some((score, c));
                }
            }
            if let Some((_, c)) = best {
                for (k, t, y) in c {
                    shift(&mut objs[k], t);
                    if let Some(y) = y {
                        objs[k].yaw = y;
                        if !snapped.contains(&k) {
                            snapped.push(k);
                        }
                    }
                }
                changed = true;
            }
        }
        if !changed {
            break;
        }
    }
    let moved_m: Vec<f64> = objs
        .iter()
        .zip(&start)
        .map(|(o, s)| (DVec2::new(o.position[0] as f64, o.position[2] as f64) - *s).length())
        .collect();
    let collisions_left = (0..n)
        .flat_map(|i| (i + 1..n).map(move |j| (i, j)))
        .filter(|(i, j)| objs[*i].collides(&objs[*j], COLLISION_TOL))
        .count();
    let outside_left = (0..n).filter(|i| ctx.outside(&objs[*i]) > SETTLE_OUT_TOL).count();
    let door_left = (0..n).filter(|i| ctx.door(&objs[*i]) > COLLISION_TOL).count();
    snapped.sort_unstable();
    let max_moved_m = moved_m.iter().copied().fold(0.0, f64::max);
    let mean_moved_m = if n == 0 { 0.0 } else { moved_m.iter().sum::<f64>() / n as f64 };
    SettleReport { moved_m, snapped, mean_moved_m, max_moved_m, iterations, collisions_left, outside_left, door_left }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// settle.json is read back by `hierrel eval`: its numbers must come back to
    /// the last bit (serde_json's `float_roundtrip`; without it this value came back
    /// one unit in the last place off).
    #[test]
    fn the_summary_round_trips_exactly() {
        let s = SettleSummary { mean_moved_m: 0.1 + 0.2, max_moved_m: 2.1512762026663554, unresolved_rooms: 1 };
        let back: SettleSummary =
            serde_json::from_str(&serde_json::to_string_pretty(&s).expect("json")).expect("parse");
        assert_eq!(back, s);
    }
    use crate::classes::RoomType;
    use crate::metrics::{collisions, out_of_floor};
    use crate::scene::{Door, FeatureSource, FloorPlan};

    fn obj(class: &str, x: f32, z: f32, hx: f32, hz: f32, yaw: f32) -> SceneObject {
        SceneObject::on_floor(class, x, z, [hx, 0.4, hz], yaw)
    }

    fn room(objects: Vec<SceneObject>, floor: FloorPlan) -> Scene {
        Scene {
            id: "t".into(),
            room_type: RoomType::Bedroom,
            floor,
            doors: Vec::new(),
            ceiling_height: crate::scene::DEFAULT_CEILING_M,
            objects,
            feature_source: FeatureSource::Zero,
            split: None,
        }
    }

    fn square(h: f64) -> FloorPlan {
        FloorPlan::rectangle(DVec2::splat(-h), DVec2::splat(h))
    }

    /// An L: 4 × 4 m with the (+x, +z) 2 × 2 m quarter missing.
    fn l_floor() -> FloorPlan {
        FloorPlan::l_shape(2.0)
    }

    #[test]
    fn a_planted_overlap_is_removed_with_a_small_move() {
        let mut s = room(
            vec![obj("double_bed", 0.0, 0.0, 0.8, 1.0, 0.0), obj("nightstand", 0.95, 0.0, 0.25, 0.25, 0.0)],
            square(3.0),
        );
        assert_eq!(collisions(std::slice::from_ref(&s)).col_obj, 1.0);
        let r = settle(&mut s, &[], &SettleOptions::default());
        assert!(r.resolved(), "{r:?}");
        assert_eq!(collisions(std::slice::from_ref(&s)).col_obj, 0.0);
        // The overlap was 0.1 m deep: the two moves add up to about that.
        let total: f64 = r.moved_m.iter().sum();
        assert!((total - 0.102).abs() < 0.01, "{r:?}");
    }

    #[test]
    fn a_planted_out_of_floor_object_moves_in_and_the_l_notch_is_left() {
        // A wardrobe standing in the notch of the L, partly off the floor.
        let mut s = room(vec![obj("wardrobe", 0.6, 0.6, 0.5, 0.3, 0.0)], l_floor());
        assert_eq!(out_of_floor(std::slice::from_ref(&s)).0, 1.0);
        let r = settle(&mut s, &[], &SettleOptions::default());
        assert!(r.resolved(), "{r:?}");
        assert_eq!(out_of_floor(std::slice::from_ref(&s)).0, 0.0);
        assert!(r.max_moved_m < 1.2, "{r:?}");
        // Wholly outside: brought back in too.
        let mut s = room(vec![obj("wardrobe", 3.0, -1.0, 0.5, 0.3, 0.0)], l_floor());
        let r = settle(&mut s, &[], &SettleOptions::default());
        assert!(r.resolved(), "{r:?}");
    }

    #[test]
    fn a_valid_room_does_not_move_and_a_lamp_above_a_bed_is_no_collision() {
        let mut lamp = obj("pendant_lamp", 0.0, 0.0, 0.3, 0.3, 0.0);
        lamp.position[1] = 2.4;
        lamp.size[1] = 0.2;
        let objects =
            vec![obj("double_bed", 0.0, 0.0, 0.8, 1.0, 0.3), obj("nightstand", 1.2, 0.0, 0.25, 0.25, 0.0), lamp];
        let mut s = room(objects.clone(), square(3.0));
        let r = settle(&mut s, &[], &SettleOptions::default());
        assert!(r.resolved());
        assert_eq!(r.max_moved_m, 0.0);
        assert_eq!(s.objects, objects);
    }

    #[test]
    fn near_axis_yaws_are_squared_up_when_asked() {
        let objects = vec![obj("double_bed", 0.0, 0.0, 0.8, 1.0, 0.07), obj("wardrobe", 2.0, 2.0, 0.5, 0.3, 0.5)];
        let square_up = SettleOptions { square_up: true, ..SettleOptions::default() };
        let mut s = room(objects.clone(), square(3.0));
        let r = settle(&mut s, &[], &square_up);
        assert_eq!((r.snapped.clone(), r.max_moved_m), (vec![0], 0.0));
        assert_eq!(s.objects[0].yaw, 0.0);
        // 29° is no near-axis yaw: left.
        assert_eq!(s.objects[1].yaw, 0.5);
        let mut s = room(objects.clone(), square(3.0));
        let r = settle(&mut s, &[], &SettleOptions::default());
        assert!(r.snapped.is_empty() && s.objects == objects);
        // Not where squaring up would make a collision: the bed's corner would enter it.
        // (The squared bed's side would run 3 cm into the nightstand at its foot.)
        let tight = vec![obj("double_bed", 0.0, 0.0, 0.8, 1.0, 0.07), obj("nightstand", 1.02, -0.85, 0.25, 0.15, 0.0)];
        let mut s = room(tight.clone(), square(3.0));
        assert_eq!(collisions(std::slice::from_ref(&s)).col_obj, 0.0);
        let r = settle(&mut s, &[], &square_up);
        assert!(r.snapped.is_empty() && s.objects == tight, "{r:?}");
    }

    #[test]
    fn fixed_objects_never_move_and_doors_stay_free() {
        let mut s = room(
            vec![obj("double_bed", 0.0, 0.0, 0.8, 1.0, 0.0), obj("wardrobe", 0.5, 0.0, 0.5, 0.3, 0.0)],
            square(3.0),
        );
        let before = s.objects[0].clone();
        let r = settle(&mut s, &[true], &SettleOptions::default());
        assert!(r.resolved(), "{r:?}");
        assert_eq!(s.objects[0], before);
        assert!(r.moved_m[1] > 0.0);
        // A chair in the door's clearance zone leaves it.
        let mut s = room(vec![obj("armchair", 0.0, -2.6, 0.3, 0.3, 0.0)], square(3.0));
        s.doors.push(Door { center: [0.0, -3.0], width: 0.9, inward: [0.0, 1.0] });
        let r = settle(&mut s, &[], &SettleOptions::default());
        assert!(r.resolved(), "{r:?}");
        assert!(box_intersection_area(&s.objects[0].footprint(), &s.doors[0].clearance_zone()) <= COLLISION_TOL);
    }

    /// A living-floor room of the demo (seed 2026, room 5): a 2 m TV stand against the
    /// east wall across the door. At equal energy weights the settle step slid it 1.5 m
    /// along the wall, 0.47 m past the wall's end; standing on the floor comes first.
    #[test]
    fn a_door_zone_is_never_cleared_by_a_move_off_the_floor() {
        let floor = FloorPlan::rectangle(DVec2::new(-3.585, -2.476), DVec2::new(3.585, 2.476));
        let objects = vec![
            obj("multi_seat_sofa", 0.89, 0.07, 1.25, 0.5, 1.58),
            obj("tv_stand", 3.138, 0.42, 1.02, 0.23, -1.56),
            obj("coffee_table", 2.21, 0.3, 0.44, 0.4, 1.56),
            obj("lounge_chair", 2.76, -1.03, 0.32, 0.38, -1.53),
            obj("corner_side_table", 2.55, 2.21, 0.23, 0.26, -3.13),
            obj("corner_side_table", 0.19, 1.31, 0.22, 0.23, 1.59),
        ];
        let mut s = room(objects, floor);
        s.doors.push(Door { center: [3.585, 0.362], width: 0.882, inward: [-1.0, 0.0] });
        assert_eq!(out_of_floor(std::slice::from_ref(&s)).0, 0.0);
        let r = settle(&mut s, &[], &SettleOptions::default());
        assert_eq!(out_of_floor(std::slice::from_ref(&s)).0, 0.0, "{r:?}\n{:?}", s.objects);
        assert_eq!(r.outside_left, 0, "{r:?}");
        assert!(r.resolved(), "{r:?}\n{:?}", s.objects);
    }

    /// Two pieces on one wall, a wardrobe and a shallower shelf run 45 cm into each
    /// other along it: the shortest clearing move (40 cm) takes the wardrobe straight
    /// off its wall into the room; the settle step slides them apart along the wall.
    #[test]
    fn pieces_against_a_wall_slide_along_it_rather_than_leave_it() {
        let objects = vec![obj("wardrobe", 0.0, -2.68, 0.5, 0.3, 0.0), obj("shelf", 0.45, -2.78, 0.4, 0.2, 0.0)];
        let mut s = room(objects, square(3.0));
        let edges = s.floor.boundary_edges();
        assert!(s.objects.iter().all(|o| crate::metrics::back_to_wall(o, &s.floor, &edges)));
        let r = settle(&mut s, &[], &SettleOptions::default());
        assert!(r.resolved(), "{r:?}");
        for o in &s.objects {
            assert!(crate::metrics::back_to_wall(o, &s.floor, &edges), "{} left its wall: {:?}", o.class, s.objects);
        }
        // Off the floor, nothing holds them to a wall: the shortest move is taken.
        let mut s = room(
            vec![obj("wardrobe", 0.0, -2.68, 0.5, 0.3, 0.0), obj("shelf", 0.45, -2.78, 0.4, 0.2, 0.0)],
            square(3.0),
        );
        let free = SettleOptions { keep_on_floor: false, ..SettleOptions::default() };
        let r = settle(&mut s, &[], &free);
        assert!(r.resolved() && (r.moved_m.iter().sum::<f64>() - 0.402).abs() < 1e-3, "{r:?}");
    }

    #[test]
    fn near_axis_angles_snap_only_when_it_helps_and_impossible_rooms_end() {
        // A bed turned 5° in a corner: pushing alone cannot clear both walls as well
        // as squaring it up.
        let mut s = room(
            vec![obj("double_bed", -0.7, -0.5, 0.8, 1.0, 0.09)],
            FloorPlan::rectangle(DVec2::new(-1.5, -1.5), DVec2::new(1.5, 1.5)),
        );
        let r = settle(&mut s, &[], &SettleOptions::default());
        assert!(r.resolved(), "{r:?}");
        // Five wardrobes in a 1.5 m square room: bounded, reported.
        let objects = (0..5).map(|k| obj("wardrobe", k as f32 * 0.1, 0.0, 0.5, 0.3, 0.0)).collect();
        let mut s = room(objects, square(0.75));
        let r = settle(&mut s, &[], &SettleOptions::default());
        assert!(!r.resolved());
        assert!(r.iterations <= SettleOptions::default().max_iterations);
        assert!(s.objects.iter().all(|o| o.position.iter().all(|v| v.is_finite())));
    }
}
