//! Physical guidance at sampling time (after PhyScene): during the last `K` denoising
//! steps the posterior mean is moved along the negative gradient of differentiable
//! penalties evaluated on the denoised layout `x̄0`, on the boxes' ground-plane
//! translations (and, when [`GuidanceConfig::angle_weight`] is above 0, their
//! angles) only: sizes, classes and features stay the network's.
//!
//! The penalties are areas in m² (each object's footprint, whatever the room's
//! scale), weighted by dimensionless weights that set how the terms trade off where
//! several act on one object:
//!
//! * **collision** — the exact footprint intersection, plus the square of the
//!   separating-axis penetration depth, of every pair of real objects whose vertical
//!   extents overlap by more than [`COLLISION_TOL`] (the rule of Col_obj: a pendant
//!   lamp above a bed is no collision and feels no push), by Sutherland–Hodgman
//!   clipping of the rotated boxes ([`clipped_area`]); the depth term gives a push
//!   when one footprint lies wholly inside the other, where the area is flat;
//! * **floor** — the part of each footprint outside the floor polygon (any simple
//!   polygon, L-shapes included: the floor is the subject clipped by the box), plus
//!   the mean distance of its corners outside the floor times its half-perimeter, so
//!   an object wholly off the floor still feels a pull back;
//! * **door** — the footprint area inside each door's clearance zone (plus the
//!   squared penetration depth, as for collisions), for objects whose bottom is below
//!   [`DOOR_HEIGHT_M`]; the zone is mirrored through the wall so the shortest way out
//!   never points into it.
//!
//! **The step.** A plain gradient step on an area moves an object by a constant
//! amount whatever the overlap's depth (the gradient of `ℓ·d` is the contact length
//! `ℓ`), so a 1 cm contact is pushed as far as a 30 cm one — measured, that costs
//! FID (+16 % on 1000 bedrooms at 20 cm a step). Each object instead takes Polyak's
//! step on its share `P` of the penalty (its floor and door terms, half of each pair
//! term): `Δ = −P·g/|g|²`, the move that clears the share to first order (a 10 cm
//! overlap moves 10 cm, split between the two objects), then clipped to ±`clip`
//! metres along x and along z. PhyScene clips each element to ±0.1 in normalised
//! units, 25–35 cm at our bounds; we clip in metres so the limit means the same in
//! every room type, and by default spread [`DEFAULT_TRAVEL_M`] over the guided steps
//! (20 cm a step for DDIM-50's last 10 steps): the clip only bounds wild steps (an
//! object far off the floor), the step size itself follows the overlap.
//!
//! The move is applied to the sample as `√ᾱ_{t−1}·Δ` (the layout part of `x_{t−1}`
//! moves by `Δ`), which for DDIM is the same as moving `x̄0` by `Δ`; the network then
//! denoises the next step around the moved objects. Objects that are known (the kept
//! objects of completion) never move. Measured on 1000 rooms per model in
//! docs/results.md.

use crate::exact_iou::clipped_area;
use crate::floor::{outside_distance, FloorEdges};
use crate::tensors::{corners_from_parts, metric_boxes};
pub use hierrel_config::guidance::{GuidanceConfig, GuidanceMode, DEFAULT_TRAVEL_M};
use hierrel_data::dataset::{Bounds, SlotLayout};
use hierrel_scene::metrics::COLLISION_TOL;
use hierrel_scene::settle::DOOR_HEIGHT_M;
use hierrel_scene::{Door, FloorPlan};
use tch::{Device, Kind, Tensor};

/// Largest angle change (radians) per guided step when angles are guided.
pub const ANGLE_CLIP_RAD: f64 = 0.035;

/// The floors and door zones of one batch as tensors.
pub struct GuideGeometry {
    /// Floor polygons `[B, P, V, 2]` (counter-clockwise), vertex counts `[B, P]`
    /// (0 for padding), and the floor outline edges.
    floor: Option<(Tensor, Tensor, FloorEdges)>,
    /// Door clearance corners `[B, Z, 4, 2]` and validity `[B, Z]`.
    doors: Option<(Tensor, Tensor)>,
    /// Each floor's rectangles, `[B, R, 4]` (x min, z min, x max, z max; metres): with
    /// [`GuideGeometry::clear_of_doors`], first those clear of its doors' clearances
    /// ([`FloorPlan::rectangles_avoiding`]); then its inner rectangles
    /// ([`FloorPlan::inner_rectangles`]) and, last, its bounding box. What choosing each
    /// costs `[B, R]`: 0 for a rectangle on the floor, [`FALLBACK_COST`] for the bounding
    /// box, [`PADDING_COST`] for padding. With [`GuideGeometry::clear_of_doors`] and a
    /// door in the batch, what it costs an object below [`DOOR_HEIGHT_M`] on top `[B, R]`:
    /// [`DOOR_ZONE_COST`] for a rectangle that does not keep clear of its room's doors.
    floor_rects: Option<(Tensor, Tensor, Option<Tensor>)>,
    /// Each floor's outline ([`FloorEdges::outline_of`]: its walls), for the wall snap.
    walls: Option<FloorEdges>,
}

impl GuideGeometry {
    /// No floor, no doors (unconditional rooms).
    pub fn none() -> Self {
        Self { floor: None, doors: None, floor_rects: None, walls: None }
    }

    /// The floors and doors of the rooms of a batch, one entry per room.
    pub fn new(floors: &[&FloorPlan], doors: &[&[Door]], device: Device) -> Self {
        Self::build(floors, doors, false, device)
    }

    /// The same, for the door clamp ([`GuidanceConfig::clamps_doors`]): the floor clamp
    /// ([`floor_clamp_delta`]) keeps objects below [`DOOR_HEIGHT_M`] out of the doors'
    /// clearances where they fit beside them.
    pub fn clear_of_doors(floors: &[&FloorPlan], doors: &[&[Door]], device: Device) -> Self {
        Self::build(floors, doors, true, device)
    }

    fn build(floors: &[&FloorPlan], doors: &[&[Door]], clear_of_doors: bool, device: Device) -> Self {
        let b = floors.len();
        let floor = (b > 0).then(|| {
            let polys: Vec<Vec<Vec<[f32; 2]>>> = floors.iter().map(|f| f.ccw().polygons).collect();
            let np = polys.iter().map(|r| r.len()).max().unwrap_or(1).max(1);
            let nv = polys.iter().flatten().map(|p| p.len()).max().unwrap_or(3).max(3);
            let mut pts = vec![0f32; b * np * nv * 2];
            let mut count = vec![0i64; b * np];
            for (r, room) in polys.iter().enumerate() {
                for (k, p) in room.iter().enumerate() {
                    count[r * np + k] = p.len() as i64;
                    for (v, q) in p.iter().enumerate() {
                        let at = ((r * np + k) * nv + v) * 2;
                        pts[at] = q[0];
                        pts[at + 1] = q[1];
                    }
                }
            }
            let segs: Vec<Vec<[f32; 4]>> = floors.iter().map(|f| FloorEdges::segments_of(f)).collect();
            let seg_refs: Vec<&[[f32; 4]]> = segs.iter().map(|s| s.as_slice()).collect();
            (
                Tensor::from_slice(&pts).view([b as i64, np as i64, nv as i64, 2]).to_device(device),
                Tensor::from_slice(&count).view([b as i64, np as i64]).to_device(device),
                FloorEdges::new(&seg_refs, device),
            )
        });
        let nz = doors.iter().map(|d| d.len()).max().unwrap_or(0);
        // For the door clamp, each room's door clearances as axis-aligned boxes (a door
        // on a slanted wall has none: the settle step keeps its zone free).
        let zone_boxes: Vec<Vec<Rect>> = if clear_of_doors {
            doors.iter().map(|ds| ds.iter().filter_map(|d| axis_aligned(&d.clearance_zone())).collect()).collect()
        } else {
            vec![Vec::new(); doors.len()]
        };
        let any_zone = zone_boxes.iter().any(|z| !z.is_empty());
        let doors = (nz > 0).then(|| {
            let mut pts = vec![0f32; b * nz * 8];
            let mut valid = vec![false; b * nz];
            for (r, ds) in doors.iter().enumerate() {
                for (k, d) in ds.iter().enumerate() {
                    valid[r * nz + k] = true;
                    // The zone mirrored through the wall as well: its area beyond the wall is
                    // off the floor anyway, and the shortest way out of it then never
                    // points into the wall.
                    let z = d.clearance_zone();
                    let inward = z.axis_z();
                    let deep = hierrel_scene::OrientedBox::new(
                        z.center - inward * z.half.y,
                        glam::DVec2::new(z.half.x, 2.0 * z.half.y),
                        z.yaw,
                    );
                    for (c, p) in deep.corners().iter().enumerate() {
                        let at = ((r * nz + k) * 4 + c) * 2;
                        pts[at] = p.x as f32;
                        pts[at + 1] = p.y as f32;
                    }
                }
            }
            (
                Tensor::from_slice(&pts).view([b as i64, nz as i64, 4, 2]).to_device(device),
                Tensor::from_slice(&valid).view([b as i64, nz as i64]).to_device(device),
            )
        });
        let floor_rects = (b > 0).then(|| {
            // Per room: (rectangle, rank, whether it ignores a door).
            let rects: Vec<Vec<(Rect, f64, bool)>> = floors
                .iter()
                .enumerate()
                .map(|(i, f)| {
                    let zones = zone_boxes.get(i).map(|z| z.as_slice()).unwrap_or(&[]);
                    let has = !zones.is_empty();
                    let clear = if has { f.rectangles_avoiding(zones) } else { Vec::new() };
                    let mut r: Vec<_> = clear.into_iter().map(|q| (q, 0.0, false)).collect();
                    r.extend(f.inner_rectangles().into_iter().map(|q| (q, 0.0, has)));
                    r.push((f.bounds(), FALLBACK_COST, has));
                    r
                })
                .collect();
            let nr = rects.iter().map(|r| r.len()).max().unwrap_or(1);
            let mut v = vec![0f32; b * nr * 4];
            let mut rank = vec![PADDING_COST as f32; b * nr];
            let mut door = vec![0f32; b * nr];
            for (i, rs) in rects.iter().enumerate() {
                for (k, ((lo, hi), cost, ignores_door)) in rs.iter().enumerate() {
                    rank[i * nr + k] = *cost as f32;
                    door[i * nr + k] = if *ignores_door { DOOR_ZONE_COST as f32 } else { 0.0 };
                    v[(i * nr + k) * 4..(i * nr + k + 1) * 4].copy_from_slice(&[
                        lo.x as f32,
                        lo.y as f32,
                        hi.x as f32,
                        hi.y as f32,
                    ]);
                }
            }
            let shape = [b as i64, nr as i64];
            (
                Tensor::from_slice(&v).view([b as i64, nr as i64, 4]).to_device(device),
                Tensor::from_slice(&rank).view(shape).to_device(device),
                any_zone.then(|| Tensor::from_slice(&door).view(shape).to_device(device)),
            )
        });
        let walls = (b > 0).then(|| {
            let outlines: Vec<Vec<[f32; 4]>> = floors.iter().map(|f| FloorEdges::outline_of(f)).collect();
            let refs: Vec<&[[f32; 4]]> = outlines.iter().map(|o| o.as_slice()).collect();
            FloorEdges::new(&refs, device)
        });
        Self { floor, doors, floor_rects, walls }
    }

    /// True when the batch has floor plans (built by [`GuideGeometry::new`] from at
    /// least one room), so the floor and door penalties can act.
    pub fn has_floor(&self) -> bool {
        self.floor.is_some()
    }
}

/// An axis-aligned rectangle `(min, max)`, metres.
type Rect = (glam::DVec2, glam::DVec2);

/// The axis-aligned box of an oriented box square to the axes (its yaw within 0.01 rad
/// of a multiple of 90°), else `None`.
fn axis_aligned(zone: &hierrel_scene::OrientedBox) -> Option<Rect> {
    let q = std::f64::consts::FRAC_PI_2;
    ((zone.yaw / q - (zone.yaw / q).round()).abs() * q <= 0.01).then(|| zone.aabb())
}

/// The separating-axis penetration depth `[N]` (m, 0 when apart) of box pairs given
/// by their corners `[N, 4, 2]`: over the four edge normals, the shortest move that
/// separates their projections. Unlike the overlap area it has a gradient when one footprint
/// lies wholly inside the other (a nightstand inside a bed), and it grows with the
/// depth, so deep overlaps are pushed hardest.
fn penetration_depth(a: &Tensor, b: &Tensor) -> Tensor {
    let axis = |c: &Tensor, i: i64, j: i64| {
        let e = c.select(1, j) - c.select(1, i);
        &e / e.norm_scalaropt_dim(2, [-1], true).clamp_min(1e-9)
    };
    let axes = [axis(a, 0, 1), axis(a, 1, 2), axis(b, 0, 1), axis(b, 1, 2)];
    let mut depth: Option<Tensor> = None;
    for u in &axes {
        let proj = |c: &Tensor| (c * u.unsqueeze(1)).sum_dim_intlist(-1, false, c.kind()); // [N, 4]
        let (pa, pb) = (proj(a), proj(b));
        // The shorter way out along `u` (for a contained box too: not the overlap).
        let over = (pa.amax(-1, false) - pb.amin(-1, false)).minimum(&(pb.amax(-1, false) - pa.amin(-1, false)));
        depth = Some(match depth {
            None => over,
            Some(d) => d.minimum(&over),
        });
    }
    depth.map(|d| d.clamp_min(0.0)).unwrap_or_else(|| a.zeros_like())
}

/// The penalties (m², each already weighted) of a layout whose real-object
/// footprints are `corners [B, S, 4, 2]`.
struct Penalty {
    collision: Tensor,
    floor: Tensor,
    door: Tensor,
    /// Each object's share `[B·S]`: its floor and door terms and half of each of
    /// its pair terms (so the shares add up to the total).
    per_object: Tensor,
}

/// The real (non-empty) slots of a layout `[B, S, D]`: arg-max class not "empty".
pub fn real_slots(x0: &Tensor, lay: &SlotLayout) -> Tensor {
    let cls = x0.narrow(-1, lay.class_range().start as i64, (lay.n_classes() + 1) as i64);
    cls.argmax(-1, false).ne(lay.n_classes() as i64)
}

fn penalties(
    cfg: &GuidanceConfig,
    corners: &Tensor,
    real: &Tensor,
    half: &Tensor,
    y_range: (&Tensor, &Tensor),
    geo: &GuideGeometry,
) -> Penalty {
    let (b, s) = (corners.size()[0], corners.size()[1]);
    let dev = corners.device();
    let kind = corners.kind();
    let zero = || Tensor::zeros([], (kind, dev));
    let (bottom, top) = y_range;
    let mut pen =
        Penalty { collision: zero(), floor: zero(), door: zero(), per_object: Tensor::zeros([b * s], (kind, dev)) };
    if cfg.mode.collision() && cfg.collision_weight > 0.0 {
        let vertical = top.unsqueeze(2).minimum(&top.unsqueeze(1)) - bottom.unsqueeze(2).maximum(&bottom.unsqueeze(1));
        let upper = Tensor::ones([s, s], (Kind::Bool, dev)).triu(1).unsqueeze(0);
        let pairs = real
            .unsqueeze(2)
            .logical_and(&real.unsqueeze(1))
            .logical_and(&upper)
            .logical_and(&vertical.gt(COLLISION_TOL));
        let idx = pairs.nonzero(); // [N, 3]: room, i, j
        if idx.size()[0] > 0 {
            let flat = corners.view([b * s, 4, 2]);
            let (r, i, j) = (idx.select(1, 0), idx.select(1, 1), idx.select(1, 2));
            let a = flat.index_select(0, &(&r * s + &i));
            let c = flat.index_select(0, &(&r * s + &j));
            let four = Tensor::full([idx.size()[0]], 4i64, (Kind::Int64, dev));
            let area = clipped_area(&a, &four, &c, 12);
            let depth = penetration_depth(&a, &c);
            let pair = (area + &depth * &depth) * cfg.collision_weight;
            pen.collision = pair.sum(kind);
            let half_pair = &pair * 0.5;
            pen.per_object =
                pen.per_object.index_add(0, &(&r * s + &i), &half_pair).index_add(0, &(&r * s + &j), &half_pair);
        }
    }
    if cfg.mode.floor() {
        // The floor and the doors are weighted apart: either may be switched off alone.
        if let (Some((poly, count, edges)), true) = (&geo.floor, cfg.floor_weight > 0.0) {
            let idx = real.nonzero(); // [N, 2]
            let n = idx.size()[0];
            if n > 0 {
                let (np, nv) = (poly.size()[1], poly.size()[2]);
                let (r, i) = (idx.select(1, 0), idx.select(1, 1));
                let boxes = corners.view([b * s, 4, 2]).index_select(0, &(&r * s + &i)); // [N, 4, 2]
                let subj = poly.index_select(0, &r).view([n * np, nv, 2]).to_kind(kind);
                let cnt = count.index_select(0, &r).view([n * np]);
                let clip = boxes.unsqueeze(1).expand([n, np, 4, 2], false).reshape([n * np, 4, 2]);
                let inside =
                    clipped_area(&subj, &cnt, &clip, 2 * nv + 8).view([n, np]).sum_dim_intlist(-1, false, kind);
                let h = half.view([b * s, 2]).index_select(0, &(&r * s + &i));
                let area = h.select(-1, 0) * h.select(-1, 1) * 4.0;
                let outside = (&area - inside).clamp_min(0.0) * cfg.floor_weight;
                // Corners off the floor, each against its own room's outline.
                let far = outside_distance(&corners.view([b, s * 4, 2]), edges).view([b, s, 4]);
                let pull =
                    (far.mean_dim(-1, false, kind) * (half.select(-1, 0) + half.select(-1, 1)) * real.to_kind(kind))
                        .view([b * s])
                        * cfg.floor_weight;
                pen.floor = outside.sum(kind) + pull.sum(kind);
                pen.per_object = pen.per_object.index_add(0, &(&r * s + &i), &outside) + pull;
            }
        }
        if let (Some((zones, valid)), true) = (&geo.doors, cfg.door_weight > 0.0) {
            let nz = zones.size()[1];
            let low = real.logical_and(&bottom.lt(DOOR_HEIGHT_M)).unsqueeze(2).logical_and(&valid.unsqueeze(1)); // [B, S, Z]
            let idx = low.nonzero(); // room, slot, zone
            let n = idx.size()[0];
            if n > 0 {
                let (r, i, z) = (idx.select(1, 0), idx.select(1, 1), idx.select(1, 2));
                let boxes = corners.view([b * s, 4, 2]).index_select(0, &(&r * s + &i));
                let zc = zones.view([b * nz, 4, 2]).index_select(0, &(&r * nz + &z)).to_kind(kind);
                let four = Tensor::full([n], 4i64, (Kind::Int64, dev));
                let depth = penetration_depth(&boxes, &zc);
                let term = (clipped_area(&boxes, &four, &zc, 12) + &depth * &depth) * cfg.door_weight;
                pen.door = term.sum(kind);
                pen.per_object = pen.per_object.index_add(0, &(&r * s + &i), &term);
            }
        }
    }
    pen
}

/// The penalty totals of one layout (m², weighted), for reports and tests.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PenaltyValues {
    /// Collision term over every overlapping pair of the batch, m² × weight.
    pub collision: f64,
    /// Out-of-floor term (area outside plus the corner pull) over the batch, m² × weight.
    pub floor: f64,
    /// Door-clearance term over the batch, m² × weight.
    pub door: f64,
}

/// The penalty totals as a detached `[3]` tensor (collision, floor, door): read only
/// when asked, so a guided sampling step does not wait on the device for them.
#[derive(Debug)]
pub struct Penalties(Tensor);

impl Penalties {
    /// The three totals read back to the host (this waits for the device).
    pub fn values(&self) -> PenaltyValues {
        let v = |k: i64| self.0.double_value(&[k]);
        PenaltyValues { collision: v(0), floor: v(1), door: v(2) }
    }
}

/// The guidance move for a denoised layout `x0 [B, S, D]` (normalised units, the
/// same shape; zero outside the x, z and angle channels): one clipped Polyak step
/// per object on its share of the penalties. `movable [B, S]` (bool) marks slots that may move.
pub fn guidance_delta(
    cfg: &GuidanceConfig,
    clip_m: f64,
    x0: &Tensor,
    movable: &Tensor,
    geo: &GuideGeometry,
    bounds: &Bounds,
    lay: &SlotLayout,
) -> (Tensor, Penalties) {
    let x0 = x0.detach().to_kind(Kind::Float);
    let real = real_slots(&x0, lay);
    let m = metric_boxes(&x0, bounds);
    let pos = m.position.detach();
    let half3 = m.half.detach();
    let pxz = Tensor::stack(&[pos.select(-1, 0), pos.select(-1, 2)], -1).set_requires_grad(true);
    let half = Tensor::stack(&[half3.select(-1, 0), half3.select(-1, 2)], -1);
    let (c, s) = (x0.select(-1, 6), x0.select(-1, 7));
    let yaw0 = s.atan2(&c);
    let guide_angle = cfg.angle_weight > 0.0;
    let yaw = yaw0.detach().set_requires_grad(guide_angle);
    let (y, hy) = (pos.select(-1, 1), half3.select(-1, 1));
    let (bottom, top) = (&y - &hy, &y + &hy);
    let (b, n) = (x0.size()[0], x0.size()[1]);
    let (pen, share) = tch::with_grad(|| {
        let corners = corners_from_parts(&pxz, &half, &yaw.cos(), &yaw.sin());
        let p = penalties(cfg, &corners, &real, &half, (&bottom, &top), geo);
        let total = &p.collision + &p.floor + &p.door;
        if total.requires_grad() {
            total.backward();
        }
        let totals = Penalties(Tensor::stack(&[&p.collision, &p.floor, &p.door], 0).detach());
        (totals, p.per_object.detach().view([b, n]))
    });
    let may = real.logical_and(movable).to_kind(Kind::Float);
    let delta = x0.zeros_like();
    let g = pxz.grad();
    if g.defined() {
        // Polyak's step per object: −P·g/|g|², the move that clears the object's share
        // of the penalty to first order (for an overlap of depth d along a contact of
        // length ℓ: P = ℓd, |g| = ℓ, a move of d), then clipped.
        let g2 = (&g * &g).sum_dim_intlist(-1, true, Kind::Float).clamp_min(1e-9);
        let step = (-&g * share.unsqueeze(-1) / g2).clamp(-clip_m, clip_m) * may.unsqueeze(-1);
        set_ground_move(&delta, &step.select(-1, 0), &step.select(-1, 1), bounds);
    }
    if guide_angle {
        let g = yaw.grad();
        if g.defined() {
            let dyaw = (-g * cfg.angle_weight).clamp(-ANGLE_CLIP_RAD, ANGLE_CLIP_RAD) * &may;
            let r = (&c * &c + &s * &s).sqrt();
            let new = &yaw0 + dyaw;
            delta.select(-1, 6).copy_(&(&r * new.cos() - &c));
            delta.select(-1, 7).copy_(&(&r * new.sin() - &s));
        }
    }
    (delta, pen)
}

/// What [`floor_clamp_delta`] adds to a move (m²) into an inner rectangle along an
/// axis the object is too wide for, into the bounding box rather than an inner
/// rectangle, and into padding: each outweighs every real move (a room is at most a
/// few metres across), so an object goes into an inner rectangle it fits in, else the
/// bounding box.
const TOO_WIDE_COST: f64 = 1e4;
const FALLBACK_COST: f64 = 1e3;
const PADDING_COST: f64 = 1e8;
/// What [`floor_clamp_delta`] adds to a rectangle that does not keep clear of a door,
/// for an object below [`DOOR_HEIGHT_M`] in a room with doors: more than any real move,
/// less than a rectangle the object does not fit in, so it keeps out of door clearances
/// where it fits beside them.
const DOOR_ZONE_COST: f64 = 1e2;

/// The floor-support clamp of a denoised layout `x0` (`[B, S, D]`, unit coordinates):
/// the move (in `x0` units, translations x and z only) that brings each real, movable
/// object's footprint (its rotated box's axis-aligned extent) inside its floor, as
/// `x̄0`'s clip to ±1 keeps it inside the data's range. The floor is its inner
/// rectangles ([`FloorPlan::inner_rectangles`]: the room itself, an L's two arms, the
/// bounding box of a floor with a slanted wall): each object goes into the one it
/// needs the shortest move to, among those it fits in. With a geometry built
/// [`GuideGeometry::clear_of_doors`] (the door clamp, off by default), an object below
/// [`DOOR_HEIGHT_M`] in a room with doors goes into the floor's rectangles clear of the
/// doors' clearance zones ([`FloorPlan::rectangles_avoiding`]: the data keeps every
/// door's swing free) where it fits in one, else into an inner rectangle. An object
/// that fits in none (a long sofa across an L's corner) is clamped into the bounding
/// box instead, and one too wide for that too is centred on it along the axes it is
/// too wide for.
/// Zero without a floor
/// ([`GuideGeometry::none`]).
pub fn floor_clamp_delta(
    x0: &Tensor,
    movable: &Tensor,
    geo: &GuideGeometry,
    bounds: &Bounds,
    lay: &SlotLayout,
) -> Tensor {
    let x0 = x0.detach().to_kind(Kind::Float);
    let delta = x0.zeros_like();
    let Some((rects, rank, door)) = &geo.floor_rects else { return delta };
    let may = real_slots(&x0, lay).logical_and(movable).to_kind(Kind::Float);
    let m = metric_boxes(&x0, bounds);
    let (c, s) = (x0.select(-1, 6), x0.select(-1, 7));
    let norm = (&c * &c + &s * &s).sqrt().clamp_min(1e-6);
    let (c, s) = ((&c / &norm).abs(), (&s / &norm).abs());
    let (hx, hz) = (m.half.select(-1, 0), m.half.select(-1, 2));
    // The footprint's half extents along the world axes (local x is (c, −s), local z (s, c)).
    let ext = [&c * &hx + &s * &hz, &s * &hx + &c * &hz];
    // Per object and rectangle `[B, S, R]`: the clamped position along each axis, and
    // whether the object fits there.
    let mut targets = Vec::new();
    let inner = rank.unsqueeze(1).lt(1.0);
    let mut cost = match door {
        Some(door) => {
            let low = (m.position.select(-1, 1) - m.half.select(-1, 1)).lt(DOOR_HEIGHT_M).to_kind(Kind::Float);
            rank.unsqueeze(1) + door.unsqueeze(1) * low.unsqueeze(-1)
        }
        None => rank.unsqueeze(1),
    };
    for (k, ch) in [(0i64, 0i64), (1, 2)] {
        let p = m.position.select(-1, ch).unsqueeze(-1);
        let e = ext[k as usize].unsqueeze(-1);
        let (lo, hi) = (rects.select(-1, k).unsqueeze(1), rects.select(-1, k + 2).unsqueeze(1));
        let (a, b) = (&lo + &e, &hi - &e);
        let fits = a.le_tensor(&b);
        let target = p.maximum(&a).minimum(&b).where_self(&fits, &((&lo + &hi) * 0.5 + p.zeros_like()));
        cost = cost
            + (&target - &p).square()
            + fits.logical_not().logical_and(&inner).to_kind(Kind::Float) * TOO_WIDE_COST;
        targets.push(target);
    }
    let pick = cost.argmin(-1, true);
    let moves: Vec<Tensor> = [0i64, 2]
        .into_iter()
        .zip(&targets)
        .map(|(ch, target)| (target.gather(-1, &pick, false).squeeze_dim(-1) - m.position.select(-1, ch)) * &may)
        .collect();
    set_ground_move(&delta, &moves[0], &moves[1], bounds);
    delta
}

/// Farthest (m) the wall snap moves a piece towards the wall behind it.
pub const WALL_SNAP_M: f64 = 0.5;
/// Farthest (m) it moves a piece out of the wall (the clamp has taken it onto the floor
/// before): a wall *in front of* a piece, a piece's depth away, is never snapped to.
pub const WALL_SNAP_OUT_M: f64 = 0.1;
/// Largest angle (degrees) between a piece's back and a wall's normal the snap acts on.
pub const WALL_SNAP_DEGREES: f64 = 20.0;

/// Per class of a model's slot layout (the empty class last), the data's gap between a
/// wall piece's back and its wall (a card's `walls`, m), NaN for a class that is no
/// wall class: the `gaps` of [`wall_snap_delta`].
pub fn wall_gap_table(classes: &[String], walls: &std::collections::BTreeMap<String, f32>) -> Tensor {
    let v: Vec<f32> = classes.iter().map(|c| walls.get(c).copied().unwrap_or(f32::NAN)).chain([f32::NAN]).collect();
    Tensor::from_slice(&v)
}

/// The wall snap of a denoised layout `x0` (`[B, S, D]`, unit coordinates): the move
/// (in `x0` units, translations x and z only) that brings each real, movable object of
/// a wall class back onto the wall behind it. `gaps [C + 1]` is [`wall_gap_table`]. A
/// wall is behind an object when its normal lies within [`WALL_SNAP_DEGREES`] of the
/// object's back (local −z) and the midpoint of the back edge projects onto the wall
/// segment; the move is square to that wall and leaves the back corner nearest it at
/// the class's gap, and is taken when it is at most [`WALL_SNAP_M`] towards the wall
/// (or [`WALL_SNAP_OUT_M`] out of it) — of several walls, the one needing the shortest
/// move. The data stands its wall pieces at their gap exactly; a network leaves them
/// ±5–30 cm about it (docs/results.md "Why x0 models miss their walls"), and like the
/// floor clamp this puts them where the data's support is. Zero without a floor
/// ([`GuideGeometry::none`]).
pub fn wall_snap_delta(
    x0: &Tensor,
    movable: &Tensor,
    geo: &GuideGeometry,
    bounds: &Bounds,
    lay: &SlotLayout,
    gaps: &Tensor,
) -> Tensor {
    let x0 = x0.detach().to_kind(Kind::Float);
    let delta = x0.zeros_like();
    let Some(walls) = &geo.walls else { return delta };
    let cls = x0.narrow(-1, lay.class_range().start as i64, (lay.n_classes() + 1) as i64).argmax(-1, false);
    let gap = gaps.to_device(x0.device()).to_kind(Kind::Float).index_select(0, &cls.flatten(0, -1)).view_as(&cls);
    let snaps = gap.isfinite().logical_and(movable); // the empty class has no gap
    let gap = gap.nan_to_num(0.0, 0.0, 0.0).unsqueeze(-1);
    let m = metric_boxes(&x0, bounds);
    let (c, s) = (x0.select(-1, 6), x0.select(-1, 7));
    let norm = (&c * &c + &s * &s).sqrt().clamp_min(1e-6);
    let (c, s) = (&c / &norm, &s / &norm);
    let (px, pz) = (m.position.select(-1, 0), m.position.select(-1, 2));
    let (hx, hz) = (m.half.select(-1, 0), m.half.select(-1, 2));
    // The front is (s, c), local x (c, −s): the back edge's midpoint and its corners.
    let (mx, mz) = (&px - &hz * &s, &pz - &hz * &c);
    let corners = [(&mx - &hx * &c, &mz + &hx * &s), (&mx + &hx * &c, &mz - &hx * &s)];
    let seg = walls.segments.to_kind(Kind::Float).unsqueeze(1); // [B, 1, E, 4]
    let (ax, az) = (seg.select(-1, 0), seg.select(-1, 1));
    let (dx, dz) = (seg.select(-1, 2) - &ax, seg.select(-1, 3) - &az);
    let len = (&dx * &dx + &dz * &dz).sqrt().clamp_min(1e-9);
    let (ux, uz) = (&dx / &len, &dz / &len);
    // The wall's unit normal, turned to point the way the object's back does.
    // n = (−uz, ux) and the back (−s, −c): k = n · back.
    let k = &uz * s.unsqueeze(-1) - &ux * c.unsqueeze(-1);
    let sign = k.sign().where_self(&k.ne(0.0), &k.ones_like());
    let (nx, nz) = (-&uz * &sign, &ux * &sign);
    let facing = k.abs().ge(WALL_SNAP_DEGREES.to_radians().cos());
    // How far each back corner is from the wall's line along that normal.
    let reach = |(qx, qz): &(Tensor, Tensor)| (&ax - qx.unsqueeze(-1)) * &nx + (&az - qz.unsqueeze(-1)) * &nz;
    let mv = reach(&corners[0]).minimum(&reach(&corners[1])) - &gap; // [B, S, E]
    let along = (mx.unsqueeze(-1) - &ax) * &ux + (mz.unsqueeze(-1) - &az) * &uz;
    let ok = facing
        .logical_and(&along.ge(0.0))
        .logical_and(&along.le_tensor(&len))
        .logical_and(&mv.le(WALL_SNAP_M))
        .logical_and(&mv.ge(-WALL_SNAP_OUT_M))
        .logical_and(&walls.valid.unsqueeze(1))
        .logical_and(&snaps.unsqueeze(-1));
    let pick = mv.abs().where_self(&ok, &mv.full_like(1e9)).argmin(-1, true);
    let take = |t: &Tensor| t.expand_as(&mv).gather(-1, &pick, false).squeeze_dim(-1);
    let chosen = take(&ok.to_kind(Kind::Float));
    let step = take(&mv) * chosen;
    set_ground_move(&delta, &(&step * take(&nx)), &(&step * take(&nz)), bounds);
    delta
}

/// Writes a ground-plane move in metres (`dx`, `dz`, `[B, S]`) into the x and z
/// translation channels of `delta` (`[B, S, D]`, `x0` units: metres over the bounds'
/// half span), as the guidance, the floor clamp and the wall snap hand their moves back.
fn set_ground_move(delta: &Tensor, dx: &Tensor, dz: &Tensor, bounds: &Bounds) {
    let tb = &bounds.translations;
    for (ch, axis, metres) in [(0i64, 0usize, dx), (2, 2, dz)] {
        let span = (0.5 * (tb[axis + 3] - tb[axis]) as f64).max(1e-6);
        delta.select(-1, ch).copy_(&(metres / span));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec2;
    use hierrel_scene::{FeatureSource, RoomType, Scene, SceneObject};

    fn obj(class: &str, x: f32, z: f32, hx: f32, hz: f32) -> SceneObject {
        SceneObject::on_floor(class, x, z, [hx, 0.4, hz], 0.0)
    }

    fn bounds() -> Bounds {
        Bounds {
            translations: [-3.0, 0.0, -3.0, 3.0, 2.8, 3.0],
            sizes: [0.05, 0.05, 0.05, 1.5, 1.5, 1.5],
            angles: [-3.15, 3.15],
            features: [-1.0, 1.0],
        }
    }

    /// Encodes rooms as a `[B, S, D]` layout.
    fn layout(rooms: &[Vec<SceneObject>]) -> (Tensor, SlotLayout) {
        let lay = SlotLayout::new(RoomType::Bedroom);
        let mut all = Vec::new();
        for objects in rooms {
            let s = Scene {
                id: "t".into(),
                room_type: RoomType::Bedroom,
                floor: FloorPlan::rectangle(DVec2::splat(-3.0), DVec2::splat(3.0)),
                doors: Vec::new(),
                ceiling_height: hierrel_scene::DEFAULT_CEILING_M,
                objects: objects.clone(),
                feature_source: FeatureSource::Zero,
                split: None,
            };
            all.extend(lay.encode(&s, &bounds()).expect("encode").0);
        }
        let t = Tensor::from_slice(&all).view([rooms.len() as i64, lay.slots as i64, lay.dim() as i64]);
        (t, lay)
    }

    fn metres(delta: &Tensor, room: i64, slot: i64) -> (f64, f64) {
        (delta.double_value(&[room, slot, 0]) * 3.0, delta.double_value(&[room, slot, 2]) * 3.0)
    }

    #[test]
    fn overlaps_are_pushed_apart_fixed_and_valid_slots_stay() {
        let cfg = GuidanceConfig::default();
        // Room 0: a nightstand 10 cm into a bed's side, and a pendant lamp above the bed;
        // room 1: a nightstand wholly inside a bed; room 2: a valid room.
        let mut lamp = obj("pendant_lamp", 0.0, 0.0, 0.3, 0.3);
        lamp.position[1] = 2.4;
        lamp.size[1] = 0.2;
        let (x, lay) = layout(&[
            vec![obj("double_bed", 0.0, 0.0, 0.8, 1.0), obj("nightstand", 0.95, 0.0, 0.25, 0.25), lamp],
            vec![obj("double_bed", 0.0, 0.0, 0.8, 1.0), obj("nightstand", 0.3, 0.1, 0.25, 0.25)],
            vec![obj("double_bed", 0.0, 0.0, 0.8, 1.0), obj("nightstand", 1.2, 0.0, 0.25, 0.25)],
        ]);
        let movable = Tensor::ones([3, lay.slots as i64], (Kind::Bool, Device::Cpu));
        let (d, pen) = guidance_delta(&cfg, 0.2, &x, &movable, &GuideGeometry::none(), &bounds(), &lay);
        let pen = pen.values();
        assert!(pen.collision > 0.0 && pen.floor == 0.0 && pen.door == 0.0);
        let (bed, stand, lamp) = (metres(&d, 0, 0), metres(&d, 0, 1), metres(&d, 0, 2));
        assert!(bed.0 < -1e-3 && stand.0 > 1e-3, "{bed:?} {stand:?}");
        assert!(stand.0 <= 0.2 + 1e-6, "clipped: {stand:?}");
        assert_eq!(lamp, (0.0, 0.0), "a lamp above the bed is no collision");
        // Containment still pushes (the depth term), outward along x.
        assert!(metres(&d, 1, 1).0 > 1e-3, "{:?}", metres(&d, 1, 1));
        assert_eq!(metres(&d, 2, 0), (0.0, 0.0));
        assert_eq!(metres(&d, 2, 1), (0.0, 0.0));
        // Only the channels of x and z move.
        let other = d.narrow(-1, 3, lay.dim() as i64 - 3).abs().sum(Kind::Float).double_value(&[]);
        assert_eq!(other + d.select(-1, 1).abs().sum(Kind::Float).double_value(&[]), 0.0);
        // A fixed bed stays; the nightstand alone moves.
        let fixed = Tensor::from_slice(&[false, true, true, true, true, true, true, true, true, true, true, true])
            .view([1, 12])
            .expand([3, 12], false);
        let (d, _) = guidance_delta(&cfg, 0.2, &x, &fixed, &GuideGeometry::none(), &bounds(), &lay);
        assert_eq!(metres(&d, 0, 0), (0.0, 0.0));
        assert!(metres(&d, 0, 1).0 > 1e-3);
        // Repeated steps separate the pair.
        let mut y = x.shallow_clone();
        for _ in 0..10 {
            let (d, _) = guidance_delta(&cfg, 0.05, &y, &movable, &GuideGeometry::none(), &bounds(), &lay);
            y = &y + d;
        }
        let (_, pen) = guidance_delta(&cfg, 0.05, &y, &movable, &GuideGeometry::none(), &bounds(), &lay);
        let pen = pen.values();
        assert!(pen.collision < 1e-6, "{pen:?}");
    }

    #[test]
    fn objects_off_an_l_floor_or_in_a_door_zone_are_pulled_in() {
        let cfg = GuidanceConfig::default();
        let l = FloorPlan::l_shape(2.0);
        // Room 0: a wardrobe in the notch; room 1: one wholly outside (beyond x = 2);
        // room 2: a chair in front of a door in the wall z = −2.
        let door = Door { center: [0.0, -2.0], width: 0.9, inward: [0.0, 1.0] };
        let (x, lay) = layout(&[
            vec![obj("wardrobe", 0.4, 0.6, 0.5, 0.3)],
            vec![obj("wardrobe", 2.8, -1.0, 0.5, 0.3)],
            vec![obj("chair", 0.1, -1.6, 0.3, 0.3)],
        ]);
        let floors = [&l, &l, &l];
        let no: Vec<Door> = Vec::new();
        let geo = GuideGeometry::new(&floors, &[&no, &no, std::slice::from_ref(&door)], Device::Cpu);
        let movable = Tensor::ones([3, lay.slots as i64], (Kind::Bool, Device::Cpu));
        let (d, pen) = guidance_delta(&cfg, 0.2, &x, &movable, &geo, &bounds(), &lay);
        let pen = pen.values();
        assert!(pen.floor > 0.0 && pen.door > 0.0);
        let notch = metres(&d, 0, 0);
        assert!(notch.0 < -1e-3 || notch.1 < -1e-3, "{notch:?}");
        assert!(metres(&d, 1, 0).0 < -1e-3, "{:?}", metres(&d, 1, 0));
        // Out of the door zone by the shorter way, sideways here, and never into the wall.
        let chair = metres(&d, 2, 0);
        assert!(chair.0 > 1e-3 && chair.1 > -1e-6, "out of the door zone: {chair:?}");
        // Collision-only guidance leaves them.
        let only = GuidanceConfig { mode: GuidanceMode::Collision, ..cfg.clone() };
        let (d, _) = guidance_delta(&only, 0.2, &x, &movable, &geo, &bounds(), &lay);
        assert_eq!(d.abs().sum(Kind::Float).double_value(&[]), 0.0);
        // The door term does not hang on the floor's weight.
        let doors_only = GuidanceConfig { floor_weight: 0.0, ..cfg.clone() };
        let (d, pen) = guidance_delta(&doors_only, 0.2, &x, &movable, &geo, &bounds(), &lay);
        let pen = pen.values();
        assert!(pen.floor == 0.0 && pen.door > 0.0, "{pen:?}");
        assert!(metres(&d, 2, 0).0 > 1e-3 && metres(&d, 1, 0).0.abs() < 1e-9);
    }

    #[test]
    fn the_floor_clamp_brings_footprints_inside_the_floor() {
        // A 4 × 3 m floor (x −2..2, z −1.5..1.5). Room 0: a wardrobe 10 cm through the
        // +x wall; a bed turned 90° whose turned extent (1.0 along x) crosses −x; a
        // nightstand inside (stays); room 1: the same wardrobe but not movable, and a
        // sofa inside.
        let floor = FloorPlan::rectangle(DVec2::new(-2.0, -1.5), DVec2::new(2.0, 1.5));
        let geo = GuideGeometry::new(&[&floor, &floor], &[&[], &[]], Device::Cpu);
        let (x, lay) = layout(&[
            vec![
                obj("wardrobe", 1.8, 0.0, 0.3, 0.3),
                SceneObject::on_floor("double_bed", -1.2, 0.2, [0.8, 0.4, 1.0], std::f32::consts::FRAC_PI_2),
                obj("nightstand", 0.5, 0.5, 0.25, 0.25),
            ],
            vec![obj("wardrobe", 1.8, 0.0, 0.3, 0.3), obj("sofa", 0.4, 0.0, 1.4, 0.5)],
        ]);
        let movable = Tensor::ones([2, lay.slots as i64], (Kind::Bool, Device::Cpu));
        let _ = movable.get(1).get(0).fill_(0);
        let d = floor_clamp_delta(&x, &movable, &geo, &bounds(), &lay);
        let close = |a: f64, b: f64| (a - b).abs() < 1e-4;
        let (dx, dz) = metres(&d, 0, 0);
        assert!(close(dx, -0.1) && close(dz, 0.0), "wardrobe {dx} {dz}");
        let (dx, dz) = metres(&d, 0, 1);
        assert!(close(dx, 0.2) && close(dz, 0.0), "turned bed {dx} {dz}");
        assert_eq!(metres(&d, 0, 2), (0.0, 0.0));
        assert_eq!(metres(&d, 1, 0), (0.0, 0.0), "a fixed object stays");
        // The sofa (0.4 ± 1.4 m along x) is inside: it stays.
        assert_eq!(metres(&d, 1, 1), (0.0, 0.0));
        // Empty slots never move; without a floor nothing does.
        let rest = d.narrow(1, 3, lay.slots as i64 - 3).abs().max().double_value(&[]);
        assert_eq!(rest, 0.0);
        let none = floor_clamp_delta(&x, &movable, &GuideGeometry::none(), &bounds(), &lay);
        assert_eq!(none.abs().max().double_value(&[]), 0.0);
        // A 3 m sofa on a 2.8 m-wide floor (x −1..1.8): centred on it along x.
        let (wide, _) = layout(&[vec![obj("sofa", 0.7, 0.0, 1.5, 0.5)]]);
        let small = FloorPlan::rectangle(DVec2::new(-1.0, -1.5), DVec2::new(1.8, 1.5));
        let g1 = GuideGeometry::new(&[&small], &[&[]], Device::Cpu);
        let one = Tensor::ones([1, lay.slots as i64], (Kind::Bool, Device::Cpu));
        let (dx, _) = metres(&floor_clamp_delta(&wide, &one, &g1, &bounds(), &lay), 0, 0);
        assert!(close(dx, 0.4 - 0.7), "wider than its floor: centred, moved {dx}");
        // An L of half-size 3 (notch x > 0, z > 0): a cabinet with its corner 20 cm into
        // the notch from the lower arm moves 20 cm back down into it (the shorter way
        // out); one in the lower arm stays; one wholly in the notch goes to the nearer arm.
        let l = FloorPlan::l_shape(3.0);
        let gl = GuideGeometry::new(&[&l], &[&[]], Device::Cpu);
        let (xl, _) = layout(&[vec![
            obj("cabinet", 1.5, -0.1, 0.5, 0.3),
            obj("nightstand", 1.5, -1.0, 0.25, 0.25),
            obj("wardrobe", 1.0, 1.5, 0.6, 0.3),
        ]]);
        let d = floor_clamp_delta(&xl, &one, &gl, &bounds(), &lay);
        let (dx, dz) = metres(&d, 0, 0);
        assert!(close(dx, 0.0) && close(dz, -0.2), "into the notch {dx} {dz}");
        assert_eq!(metres(&d, 0, 1), (0.0, 0.0));
        let (dx, dz) = metres(&d, 0, 2);
        assert!(close(dx, -1.6) && close(dz, 0.0), "in the notch: to the left arm {dx} {dz}");
        // A 3.2 m-square sofa fits neither 3 m-wide arm: clamped into the bounding box
        // (x from 1.5 ± 1.6 to 1.4 ± 1.6; z stays).
        let (big, _) = layout(&[vec![obj("sofa", 1.5, 0.5, 1.6, 1.6)]]);
        let (dx, dz) = metres(&floor_clamp_delta(&big, &one, &gl, &bounds(), &lay), 0, 0);
        assert!(close(dx, -0.1) && close(dz, 0.0), "into the box {dx} {dz}");
        let (big, _) = layout(&[vec![obj("sofa", 2.0, 0.5, 1.6, 1.6)]]);
        let (dx, dz) = metres(&floor_clamp_delta(&big, &one, &gl, &bounds(), &lay), 0, 0);
        assert!(close(dx, -0.6) && close(dz, 0.0), "into the box {dx} {dz}");
    }

    #[test]
    fn the_floor_clamp_keeps_door_clearances_free() {
        // A 3 × 2.4 m floor (x −1.5..1.5, z −1.2..1.2) with a 0.8 m door in the middle of
        // the −z wall: its clearance is x −0.5..0.5, z −1.2..−0.2. Room 0: a wardrobe on
        // that wall across the door's side slides along the wall to the nearer side of
        // it; a pendant lamp over the clearance stays; a 2.8 m TV stand on the wall fits
        // beside no side of it and moves out beyond it; a bed too big to stand clear of
        // it anywhere stays on the floor where it is. Room 1: the same without the door.
        let floor = FloorPlan::rectangle(DVec2::new(-1.5, -1.2), DVec2::new(1.5, 1.2));
        let door = Door { center: [0.0, -1.2], width: 0.8, inward: [0.0, 1.0] };
        let doors: [&[Door]; 2] = [std::slice::from_ref(&door), &[]];
        let geo = GuideGeometry::clear_of_doors(&[&floor, &floor], &doors, Device::Cpu);
        let mut lamp = obj("pendant_lamp", 0.0, -0.7, 0.3, 0.3);
        lamp.position[1] = 2.4;
        lamp.size[1] = 0.2;
        let room = vec![
            obj("wardrobe", 0.2, -0.88, 0.45, 0.3),
            lamp,
            obj("tv_stand", 0.0, -0.93, 1.4, 0.25),
            obj("double_bed", 0.0, 0.0, 1.45, 1.1),
        ];
        let (x, lay) = layout(&[room.clone(), room]);
        let movable = Tensor::ones([2, lay.slots as i64], (Kind::Bool, Device::Cpu));
        let d = floor_clamp_delta(&x, &movable, &geo, &bounds(), &lay);
        let close = |a: f64, b: f64| (a - b).abs() < 1e-4;
        let (dx, dz) = metres(&d, 0, 0);
        assert!(close(dx, 0.75) && close(dz, 0.0), "wardrobe beside the door: {dx} {dz}");
        assert_eq!(metres(&d, 0, 1), (0.0, 0.0), "the lamp above the door's height");
        let (dx, dz) = metres(&d, 0, 2);
        assert!(close(dx, 0.0) && close(dz, 0.98), "TV stand beyond the clearance: {dx} {dz}");
        assert_eq!(metres(&d, 0, 3), (0.0, 0.0), "fits clear of the door nowhere: stays on the floor");
        assert_eq!(d.get(1).abs().max().double_value(&[]), 0.0, "no door: all on the floor already");
        // Without the door clamp the clamp keeps them on the floor alone.
        let raw = floor_clamp_delta(
            &x,
            &movable,
            &GuideGeometry::new(&[&floor, &floor], &doors, Device::Cpu),
            &bounds(),
            &lay,
        );
        assert_eq!(raw.abs().max().double_value(&[]), 0.0);
    }

    #[test]
    fn the_wall_snap_moves_wall_pieces_near_a_wall_onto_it() {
        // A 4 × 3 m floor (x −2..2, z −1.5..1.5); wardrobes (half 0.6 × 0.3) are the one
        // wall class, at a 2 cm gap. One per room: back 32 cm off the −z wall; 70 cm off
        // (too far); turned 45° (no wall behind it); turned 10° with its nearest back
        // corner 30 cm off; facing the −z wall 5 cm from it (the wall is in front); 5 cm
        // through the −z wall; a nightstand (no wall class) 20 cm off; the first
        // wardrobe again but fixed.
        let floor = FloorPlan::rectangle(DVec2::new(-2.0, -1.5), DVec2::new(2.0, 1.5));
        let ward = |z: f32, yaw: f32| SceneObject::on_floor("wardrobe", 0.0, z, [0.6, 1.0, 0.3], yaw);
        let ten = 10f32.to_radians();
        // Turned 10°, its back corner nearest the wall is 0.6·sin 10° + 0.3·cos 10° below the centre.
        let reach10 = 0.6 * ten.sin() + 0.3 * ten.cos();
        let rooms = vec![
            vec![ward(-1.5 + 0.3 + 0.32, 0.0)],
            vec![ward(-1.5 + 0.3 + 0.70, 0.0)],
            vec![ward(-0.5, std::f32::consts::FRAC_PI_4)],
            vec![ward(-1.5 + reach10 + 0.30, ten)],
            vec![ward(-1.5 + 0.3 + 0.05, std::f32::consts::PI)],
            vec![ward(-1.5 + 0.3 - 0.05, 0.0)],
            vec![obj("nightstand", 0.0, -1.5 + 0.25 + 0.2, 0.25, 0.25)],
            vec![ward(-1.5 + 0.3 + 0.32, 0.0)],
        ];
        let floors: Vec<&FloorPlan> = rooms.iter().map(|_| &floor).collect();
        let doors: Vec<&[Door]> = rooms.iter().map(|_| &[] as &[Door]).collect();
        let geo = GuideGeometry::new(&floors, &doors, Device::Cpu);
        let (x, lay) = layout(&rooms);
        let classes: Vec<String> = RoomType::Bedroom.classes().iter().map(|c| c.to_string()).collect();
        let gaps = wall_gap_table(&classes, &[("wardrobe".to_string(), 0.02f32)].into_iter().collect());
        let movable = Tensor::ones([rooms.len() as i64, lay.slots as i64], (Kind::Bool, Device::Cpu));
        let _ = movable.get(7).get(0).fill_(0);
        let d = wall_snap_delta(&x, &movable, &geo, &bounds(), &lay, &gaps);
        let close = |a: f64, b: f64| (a - b).abs() < 1e-4;
        let (dx, dz) = metres(&d, 0, 0);
        assert!(close(dx, 0.0) && close(dz, -0.30), "onto the wall at the gap: {dx} {dz}");
        assert_eq!(metres(&d, 1, 0), (0.0, 0.0), "too far from the wall");
        assert_eq!(metres(&d, 2, 0), (0.0, 0.0), "turned 45°");
        let (dx, dz) = metres(&d, 3, 0);
        assert!(close(dx, 0.0) && close(dz, -0.28), "turned 10°: square to the wall {dx} {dz}");
        assert_eq!(metres(&d, 4, 0), (0.0, 0.0), "the wall in front is not snapped to");
        let (dx, dz) = metres(&d, 5, 0);
        assert!(close(dx, 0.0) && close(dz, 0.07), "out of the wall to the gap {dx} {dz}");
        assert_eq!(metres(&d, 6, 0), (0.0, 0.0), "no wall class");
        assert_eq!(metres(&d, 7, 0), (0.0, 0.0), "a fixed object stays");
        assert_eq!(d.narrow(1, 1, lay.slots as i64 - 1).abs().max().double_value(&[]), 0.0, "empty slots");
        let none = wall_snap_delta(&x, &movable, &GuideGeometry::none(), &bounds(), &lay, &gaps);
        assert_eq!(none.abs().max().double_value(&[]), 0.0);
        // In an L (half-size 3, notch x > 0, z > 0) the notch's walls are walls too: a
        // wardrobe in the lower arm with its back 25 cm below the notch's lower wall
        // (z = 0), facing −z, goes up onto it.
        let l = FloorPlan::l_shape(3.0);
        let gl = GuideGeometry::new(&[&l], &[&[]], Device::Cpu);
        let (xl, _) =
            layout(&[vec![SceneObject::on_floor("wardrobe", 1.5, -0.3 - 0.25, [0.6, 1.0, 0.3], std::f32::consts::PI)]]);
        let one = Tensor::ones([1, lay.slots as i64], (Kind::Bool, Device::Cpu));
        let (dx, dz) = metres(&wall_snap_delta(&xl, &one, &gl, &bounds(), &lay, &gaps), 0, 0);
        assert!(close(dx, 0.0) && close(dz, 0.23), "onto the notch's wall {dx} {dz}");
    }

    #[test]
    fn angles_move_only_when_asked_and_stay_unit() {
        // A nightstand turned 10° with a corner in a bed: with an angle weight its yaw
        // changes too, and (cos, sin) stays a unit vector.
        let mut stand = obj("nightstand", 0.98, 0.0, 0.25, 0.25);
        stand.yaw = 0.17;
        let (x, lay) = layout(&[vec![obj("double_bed", 0.0, 0.0, 0.8, 1.0), stand]]);
        let movable = Tensor::ones([1, lay.slots as i64], (Kind::Bool, Device::Cpu));
        let plain = GuidanceConfig::default();
        let (d, _) = guidance_delta(&plain, 0.2, &x, &movable, &GuideGeometry::none(), &bounds(), &lay);
        assert_eq!(d.narrow(-1, 6, 2).abs().sum(Kind::Float).double_value(&[]), 0.0);
        let turning = GuidanceConfig { angle_weight: 1.0, ..plain };
        let (d, _) = guidance_delta(&turning, 0.2, &x, &movable, &GuideGeometry::none(), &bounds(), &lay);
        let y = &x + &d;
        let (c, s) = (y.double_value(&[0, 1, 6]), y.double_value(&[0, 1, 7]));
        let turned = s.atan2(c) - 0.17;
        assert!(turned.abs() > 1e-4 && turned.abs() <= ANGLE_CLIP_RAD + 1e-6, "{turned}");
        assert!((c * c + s * s - 1.0).abs() < 1e-5);
    }

    #[test]
    fn bad_settings_are_refused_with_the_field_named() {
        let ok = GuidanceConfig::default();
        assert!(ok.validate(50, false).is_ok());
        assert_eq!((ok.guided_steps(50), ok.clip(50)), (10, 0.2));
        let cases = [
            (GuidanceConfig { collision_weight: -1.0, ..ok.clone() }, "collision_weight"),
            (GuidanceConfig { floor_weight: f64::NAN, ..ok.clone() }, "floor_weight"),
            (GuidanceConfig { door_weight: f64::INFINITY, ..ok.clone() }, "door_weight"),
            (GuidanceConfig { last_steps: Some(51), ..ok.clone() }, "last_steps"),
            (GuidanceConfig { last_steps: Some(0), ..ok.clone() }, "last_steps"),
            (GuidanceConfig { clip_m: Some(0.0), ..ok.clone() }, "clip_m"),
            (GuidanceConfig { mode: GuidanceMode::Floor, ..ok.clone() }, "unconditional"),
        ];
        for (cfg, needle) in cases {
            let e = cfg.validate(50, false).expect_err(needle);
            assert!(e.contains(needle), "{needle}: {e}");
        }
        assert!(GuidanceConfig { mode: GuidanceMode::Floor, ..ok.clone() }.validate(50, true).is_ok());
        assert!(!GuidanceConfig::none().settles() && ok.settles());
        assert_eq!("collision".parse::<GuidanceMode>(), Ok(GuidanceMode::Collision));
        assert!("strong".parse::<GuidanceMode>().is_err());
    }
}
