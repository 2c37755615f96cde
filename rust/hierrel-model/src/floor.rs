//! Floor-plan conditioning: the room's floor polygon(s) as a 64×64 occupancy mask
//! (cell centres inside the floor are 1) over the FID-protocol square of the room
//! type (±3.1 m for bedrooms, ±6.2 m for living and dining rooms, centred on the
//! origin, where rooms are centred), and the CNN encoder that turns it into the
//! denoiser's context ([`FloorEncoder`]).

use crate::denoiser::Context;
use crate::tensors::{footprint_corners, metric_boxes, unit_to_metres};
use hierrel_data::dataset::Bounds;
use hierrel_scene::geometry::point_in_polygon;
use hierrel_scene::metrics::{WALL_BEHIND_TOL_M, WALL_DISTANCE_M};
use hierrel_scene::{FloorPlan, RoomType};
use tch::nn::{self, Module};
use tch::{Device, Kind, Tensor};

/// Side of the floor mask, cells.
pub const FLOOR_RES: usize = 64;

/// The floor mask of `floor` (row-major, row 0 at −z), `FLOOR_RES²` bytes of 0/1.
pub fn floor_mask(floor: &FloorPlan, room: RoomType) -> Vec<u8> {
    let half = room.render_half_extent();
    let cell = 2.0 * half / FLOOR_RES as f64;
    let polys = floor.polygons_f64();
    let mut out = vec![0u8; FLOOR_RES * FLOOR_RES];
    for r in 0..FLOOR_RES {
        let z = -half + (r as f64 + 0.5) * cell;
        for c in 0..FLOOR_RES {
            let x = -half + (c as f64 + 0.5) * cell;
            let p = glam::DVec2::new(x, z);
            if polys.iter().any(|poly| point_in_polygon(p, poly)) {
                out[r * FLOOR_RES + c] = 1;
            }
        }
    }
    out
}

/// Where the encoder puts a room's walls: the translation bounds the slots are
/// normalised with and the half side of the square the mask covers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FloorFrame {
    /// Object-centroid bounds along x and z, metres: `[min x, max x, min z, max z]`.
    pub bounds_xz: [f64; 4],
    /// Half side of the mask's square, metres.
    pub half: f64,
}

impl FloorFrame {
    /// The frame of a model trained on `bounds` for room type `room`.
    pub fn new(bounds: &Bounds, room: RoomType) -> Self {
        let t = &bounds.translations;
        Self { bounds_xz: [t[0] as f64, t[3] as f64, t[2] as f64, t[5] as f64], half: room.render_half_extent() }
    }

    /// Metres → the slots' unit coordinates along axis `a` (0 = x, 1 = z).
    fn unit_of(self, a: usize, v: &Tensor) -> Tensor {
        let (lo, hi) = (self.bounds_xz[2 * a], self.bounds_xz[2 * a + 1]);
        (v - lo) * (2.0 / (hi - lo).max(1e-8)) - 1.0
    }
    /// The slots' unit coordinates along axis `a` → metres.
    fn metres_of(self, a: usize, u: &Tensor) -> Tensor {
        unit_to_metres(u, self.bounds_xz[2 * a], self.bounds_xz[2 * a + 1])
    }
}

/// Number of per-slot floor inputs besides the sampled feature maps: the mask under
/// the slot's centre, the room's extent (4) and the slot's offsets to it (4).
const SLOT_GEOMETRY: i64 = 9;
/// Version-4 per-slot inputs besides those: the distances to the first wall along
/// −x, +x, −z and +z (4) and whether the slot's centre is on the floor (1).
const SLOT_WALLS: i64 = 5;
/// Per-slot inputs besides those with `model.floor_back_edges`: the vector from the midpoint of the slot's
/// back edge (in the layout estimate) to the nearest point of the outline (2, the slots'
/// unit coordinates) and that point's signed distance (1, metres, negative behind the
/// wall): how far and which way the piece must move to stand its back on its wall.
const SLOT_BACKS: i64 = 3;

/// A batch's floors as the floor encoder reads them: the masks `[B, 1, 64, 64]`
/// (float 0/1) and the outlines (version-4 models read the walls from them).
pub struct FloorInput {
    /// `[B, 1, 64, 64]` float 0/1 occupancy masks ([`floor_mask`]).
    pub masks: Tensor,
    /// The floors' outlines ([`FloorEdges::outline_of`]).
    pub outlines: FloorEdges,
}
/// Channels of the two feature maps sampled under each slot (16² and 8²).
const SAMPLED: i64 = 32 + 64;

/// The CNN encoder of the floor mask, with two outputs (see [`Context`]: a global vector and a per-slot one):
///
/// * **global**: four strided 3×3 convolutions and a linear layer (PhyScene/ATISS
///   use a ResNet-18; a binary mask needs less), added to the time embedding;
/// * **per slot**: the 16² and 8² feature maps bilinearly sampled under the slot's
///   centre (in the `x̄0` estimate; version-2 models: in the noisy `x_t`), the mask value there, the floor's bounding box in the slots'
///   own normalised coordinates and the slot's signed offsets to its four sides,
///   through an MLP into the slot's input embedding. A wall's position is then a
///   number in the same frame as the object's, which a global vector through FiLM
///   cannot give the network (with it alone a third of bedroom objects left the floor).
///
/// Both outputs start at zero (zero-initialised last layers, as ControlNet's zero
/// convolutions), so a floor model warm-starts from an unconditional one undisturbed.
#[derive(Debug)]
pub struct FloorEncoder {
    c1: nn::Conv2D,
    c2: nn::Conv2D,
    c3: nn::Conv2D,
    c4: nn::Conv2D,
    proj: nn::Linear,
    slot_mlp: nn::Sequential,
    frame: FloorFrame,
    walls_exact: bool,
    /// `model.floor_back_edges`: the bounds the slots' boxes are decoded with, for the
    /// back-edge inputs.
    backs: Option<Bounds>,
}

fn zero_linear(p: nn::Path, i: i64, o: i64) -> nn::Linear {
    nn::linear(
        p,
        i,
        o,
        nn::LinearConfig { ws_init: nn::Init::Const(0.0), bs_init: Some(nn::Init::Const(0.0)), bias: true },
    )
}

impl FloorEncoder {
    /// `global` and `slot` are the widths of the two outputs; `walls_exact` (model
    /// version 4) reads the walls from the outline, `backs` (`model.floor_back_edges`: the
    /// model's bounds) adds each slot's back edge to its nearest wall ([`FloorEncoder::forward`];
    /// it needs `walls_exact`).
    pub fn new(
        p: nn::Path,
        global: i64,
        slot: i64,
        frame: FloorFrame,
        walls_exact: bool,
        backs: Option<Bounds>,
    ) -> Self {
        let backs = backs.filter(|_| walls_exact);
        let inputs = SAMPLED
            + SLOT_GEOMETRY
            + if walls_exact { SLOT_WALLS } else { 0 }
            + if backs.is_some() { SLOT_BACKS } else { 0 };
        let conv = |i: i64, o: i64, name: &str| {
            nn::conv2d(&p / name, i, o, 3, nn::ConvConfig { stride: 2, padding: 1, ..Default::default() })
        };
        let hidden = 128;
        Self {
            c1: conv(1, 16, "c1"),
            c2: conv(16, 32, "c2"),
            c3: conv(32, 64, "c3"),
            c4: conv(64, 64, "c4"),
            proj: zero_linear(&p / "proj", 64 * 4 * 4, global),
            slot_mlp: nn::seq()
                .add(nn::linear(&p / "slot0", inputs, hidden, Default::default()))
                .add_fn(|x| x.silu())
                .add(zero_linear(&p / "slot1", hidden, slot)),
            frame,
            walls_exact,
            backs,
        }
    }

    /// The floor's bounding box `[B, 4]` as `[min x, max x, min z, max z]` in the
    /// slots' unit coordinates, exactly, from the outline's segments.
    pub fn outline_extent(&self, outlines: &FloorEdges) -> Tensor {
        let k = Kind::Float;
        let seg = outlines.segments.to_kind(k);
        let valid = outlines.valid.unsqueeze(-1);
        let big = Tensor::full([1], 1e6, (k, seg.device()));
        let mut out = Vec::new();
        for a in 0..2usize {
            let ends = Tensor::cat(&[seg.narrow(-1, a as i64, 1), seg.narrow(-1, 2 + a as i64, 1)], -1); // [B, E, 2]
            let lo = ends.where_self(&valid, &big).amin([1, 2].as_slice(), false).unsqueeze(-1);
            let hi = ends.where_self(&valid, &(-&big)).amax([1, 2].as_slice(), false).unsqueeze(-1);
            // A floor reaching beyond the mask's square is cut to it.
            let lo = lo.clamp(-self.frame.half, self.frame.half);
            let hi = hi.clamp(-self.frame.half, self.frame.half);
            out.push(self.frame.unit_of(a, &lo));
            out.push(self.frame.unit_of(a, &hi));
        }
        Tensor::cat(&out, -1)
    }

    /// The floor's bounding box `[B, 4]` as `[min x, max x, min z, max z]` in the
    /// slots' unit coordinates, from masks `[B, 1, R, R]` (an empty mask gives the
    /// whole square).
    pub fn extent(&self, masks: &Tensor) -> Tensor {
        let res = masks.size()[3];
        let cell = 2.0 * self.frame.half / res as f64;
        let m = masks.squeeze_dim(1).gt(0.5);
        // Columns (x) with floor: any over rows; rows (z): any over columns. arg-max
        // gives the first maximum, so an empty line-up gives 0 and res - 1.
        let mut out = Vec::new();
        for (a, occupied) in [(0usize, m.any_dim(1, false)), (1, m.any_dim(2, false))] {
            let occ = occupied.to_kind(Kind::Float);
            let first = occ.argmax(-1, true).to_kind(Kind::Float);
            let last = (res - 1) as f64 - occ.flip([-1]).argmax(-1, true).to_kind(Kind::Float);
            let lo = first * cell - self.frame.half;
            let hi = (last + 1.0) * cell - self.frame.half;
            out.push(self.frame.unit_of(a, &lo));
            out.push(self.frame.unit_of(a, &hi));
        }
        Tensor::cat(&out, -1)
    }

    /// The floors and the slots whose centres the floor is read under, `[B, S, D]`
    /// (translation first: the `x̄0` estimate, or `x_t`) → the two contexts. A
    /// version-4 encoder takes the room's extent from the outline and adds, per slot,
    /// the distances to the first wall along ±x and ±z ([`wall_distances`], in the
    /// slots' unit coordinates) and whether the centre is on the floor; with `backs`
    /// also the way from each slot's back edge to its nearest wall
    /// ([`nearest_outline_points`]); a version-3 one reads the extent off the mask's cells.
    pub fn forward(&self, floor: &FloorInput, x: &Tensor) -> Context {
        let masks = &floor.masks;
        let (b, s) = (x.size()[0], x.size()[1]);
        let h1 = self.c1.forward(&(masks * 2.0 - 1.0)).silu();
        let h2 = self.c2.forward(&h1).silu(); // [B, 32, 16, 16]
        let h3 = self.c3.forward(&h2).silu(); // [B, 64, 8, 8]
        let h4 = self.c4.forward(&h3).silu().flatten(1, -1);
        let global = self.proj.forward(&h4);
        // Slot centres in the mask's [-1, 1] square (x → columns, z → rows).
        let ux = x.narrow(-1, 0, 1);
        let uz = x.narrow(-1, 2, 1);
        let gx = self.frame.metres_of(0, &ux) / self.frame.half;
        let gz = self.frame.metres_of(1, &uz) / self.frame.half;
        let grid = Tensor::cat(&[&gx, &gz], -1).unsqueeze(1); // [B, 1, S, 2]
        let sample = |f: &Tensor| f.grid_sampler(&grid, 0, 0, false).squeeze_dim(2).transpose(1, 2); // [B, S, C]
        let ext = if self.walls_exact { self.outline_extent(&floor.outlines) } else { self.extent(masks) }; // [B, 4]
        let e = ext.unsqueeze(1).expand([b, s, 4], false);
        let offsets = Tensor::cat(
            &[&ux - e.narrow(-1, 0, 1), e.narrow(-1, 1, 1) - &ux, &uz - e.narrow(-1, 2, 1), e.narrow(-1, 3, 1) - &uz],
            -1,
        );
        let mut parts = vec![sample(&h2), sample(&h3), sample(masks), e, offsets];
        if self.walls_exact {
            let centres = Tensor::cat(&[&gx * self.frame.half, &gz * self.frame.half], -1); // [B, S, 2] metres
            let (dist, on_floor) = wall_distances(&centres, &floor.outlines, 2.0 * self.frame.half);
            // Metres → the slots' unit coordinates, per axis (−x, +x along x; −z, +z along z).
            let scale = |a: usize| 2.0 / (self.frame.bounds_xz[2 * a + 1] - self.frame.bounds_xz[2 * a]).max(1e-8);
            let per_axis = Tensor::from_slice(&[scale(0), scale(0), scale(1), scale(1)])
                .to_kind(Kind::Float)
                .to_device(x.device());
            parts.push(dist.to_kind(Kind::Float) * &per_axis);
            parts.push(on_floor.to_kind(Kind::Float).unsqueeze(-1) * 2.0 - 1.0);
            if let Some(bounds) = &self.backs {
                let (to_wall, signed) = tch::no_grad(|| {
                    let back = back_midpoints(&x.to_kind(Kind::Float), bounds);
                    nearest_outline_points(&back, &floor.outlines)
                });
                parts.push(to_wall * per_axis.narrow(0, 1, 2));
                parts.push(signed.unsqueeze(-1));
            }
        }
        let feats = Tensor::cat(&parts, -1);
        Context { global, slots: self.slot_mlp.forward(&feats) }
    }
}

/// From each point `[B, P, 2]` (x, z metres) of its room's outline `edges`: the
/// distance (metres) along −x, +x, −z and +z to the first wall the ray meets
/// (`[B, P, 4]`, `far` where it meets none), and whether the point is on the floor
/// (`[B, P]` bool, by the crossing number of the +x ray). Not differentiated (the
/// encoder reads the floor under a fixed layout estimate).
pub fn wall_distances(points: &Tensor, edges: &FloorEdges, far: f64) -> (Tensor, Tensor) {
    tch::no_grad(|| {
        let k = Kind::Float;
        let dev = points.device();
        let seg = edges.segments.to_kind(k).unsqueeze(1); // [B, 1, E, 4]
        let valid = edges.valid.unsqueeze(1); // [B, 1, E]
        let p = points.to_kind(k);
        let (px, pz) = (p.select(-1, 0).unsqueeze(-1), p.select(-1, 1).unsqueeze(-1)); // [B, P, 1]
        let far_t = Tensor::full([1], far, (k, dev));
        // Rays along axis `a` (0: x, 1: z) from coordinate `u` at cross-coordinate `v`:
        // a segment straddling v is met at u_at; forward (+) and backward (−) distances.
        let along = |a: i64| {
            let b = 1 - a;
            let (u0, v0, u1, v1) = (seg.select(-1, a), seg.select(-1, b), seg.select(-1, 2 + a), seg.select(-1, 2 + b));
            let (u, v) = if a == 0 { (&px, &pz) } else { (&pz, &px) };
            let straddles = v0.gt_tensor(v).logical_xor(&v1.gt_tensor(v)).logical_and(&valid); // [B, P, E]
            let dv = &v1 - &v0;
            let dv_safe = dv.where_self(&dv.abs().gt(1e-12), &Tensor::full([1], 1e-12, (k, dev)));
            let u_at = (v - &v0) * (&u1 - &u0) / &dv_safe + &u0;
            let ahead = &u_at - u;
            let fwd = straddles.logical_and(&ahead.gt(0.0));
            let bwd = straddles.logical_and(&ahead.le(0.0));
            let plus = ahead.where_self(&fwd, &far_t).amin(-1, false).clamp_max(far);
            let minus = (-&ahead).where_self(&bwd, &far_t).amin(-1, false).clamp_max(far);
            (minus, plus, fwd)
        };
        let (mx, px_d, fwd_x) = along(0);
        let (mz, pz_d, _) = along(1);
        let on_floor = fwd_x.to_kind(Kind::Int64).sum_dim_intlist(-1, false, Kind::Int64).remainder(2).eq(1);
        (Tensor::stack(&[mx, px_d, mz, pz_d], -1), on_floor)
    })
}

/// The floor plans of a batch as padded segment lists: `segments [B, E, 4]`
/// (x0, z0, x1, z1, metres) and `valid [B, E]` (padding is invalid).
pub struct FloorEdges {
    /// `[B, E, 4]` f32 edge endpoints (x0, z0, x1, z1), metres; zeros where padded.
    pub segments: Tensor,
    /// `[B, E]` bool, true for a real edge, false for padding.
    pub valid: Tensor,
}

impl FloorEdges {
    /// Every polygon edge of `floor`.
    pub fn segments_of(floor: &FloorPlan) -> Vec<[f32; 4]> {
        floor
            .polygons
            .iter()
            .flat_map(|p| {
                (0..p.len()).map(move |i| [p[i][0], p[i][1], p[(i + 1) % p.len()][0], p[(i + 1) % p.len()][1]])
            })
            .collect()
    }

    /// The outline of `floor` (the edges of [`FloorPlan::boundary_edges`]: a floor
    /// mesh's shared inner edges are no walls).
    pub fn outline_of(floor: &FloorPlan) -> Vec<[f32; 4]> {
        floor.boundary_edges().iter().map(|(a, b)| [a.x as f32, a.y as f32, b.x as f32, b.y as f32]).collect()
    }

    /// Pads each room's edges (from [`FloorEdges::segments_of`]) to the longest list
    /// (at least one slot, so a room without edges is all padding) on `device`.
    pub fn new(rooms: &[&[[f32; 4]]], device: Device) -> Self {
        let e = rooms.iter().map(|r| r.len()).max().unwrap_or(0).max(1);
        let mut seg = vec![0f32; rooms.len() * e * 4];
        let mut valid = vec![false; rooms.len() * e];
        for (b, r) in rooms.iter().enumerate() {
            for (k, s) in r.iter().enumerate() {
                seg[(b * e + k) * 4..(b * e + k + 1) * 4].copy_from_slice(s);
                valid[b * e + k] = true;
            }
        }
        let n = rooms.len() as i64;
        Self {
            segments: Tensor::from_slice(&seg).view([n, e as i64, 4]).to_device(device),
            valid: Tensor::from_slice(&valid).view([n, e as i64]).to_device(device),
        }
    }
}

/// The signed distance (metres) from each point `[B, P, 2]` to its room's floor outline
/// `[B, P]`: the distance to the nearest edge, positive where the crossing-number test
/// says inside, negative outside. Differentiable in the points (the inside test is taken
/// as constant).
pub fn signed_edge_distance(points: &Tensor, edges: &FloorEdges) -> Tensor {
    let (_, dist) = edge_offsets(points, edges);
    let nearest = dist.amin(-1, false); // [B, P]
    let inside = tch::no_grad(|| inside_outline(points, edges));
    nearest.where_self(&inside, &nearest.neg())
}

/// From each point `[B, P, 2]` to every edge of its room: the offset from the edge's
/// nearest point to the point `[B, P, E, 2]` and its length `[B, P, E]` (1e6 on padding).
fn edge_offsets(points: &Tensor, edges: &FloorEdges) -> (Tensor, Tensor) {
    let k = points.kind();
    let seg = edges.segments.to_kind(k).unsqueeze(1); // [B, 1, E, 4]
    let (x0, z0, x1, z1) = (seg.select(-1, 0), seg.select(-1, 1), seg.select(-1, 2), seg.select(-1, 3));
    let (px, pz) = (points.select(-1, 0).unsqueeze(-1), points.select(-1, 1).unsqueeze(-1)); // [B, P, 1]
    let (dx, dz) = (&x1 - &x0, &z1 - &z0);
    let len2 = (&dx * &dx + &dz * &dz).clamp_min(1e-12);
    let t = (((&px - &x0) * &dx + (&pz - &z0) * &dz) / &len2).clamp(0.0, 1.0);
    let (ex, ez) = (&px - (&x0 + &t * &dx), &pz - (&z0 + &t * &dz));
    let valid = edges.valid.unsqueeze(1); // [B, 1, E]
    let dist = (&ex * &ex + &ez * &ez + 1e-12).sqrt().where_self(&valid, &Tensor::full([1], 1e6, (k, points.device())));
    (Tensor::stack(&[ex, ez], -1), dist)
}

/// Whether each point `[B, P, 2]` lies inside its room's outline `[B, P]` (the crossing
/// number of the +x ray; not differentiable).
fn inside_outline(points: &Tensor, edges: &FloorEdges) -> Tensor {
    let k = points.kind();
    let seg = edges.segments.to_kind(k).unsqueeze(1); // [B, 1, E, 4]
    let (x0, z0, x1, z1) = (seg.select(-1, 0), seg.select(-1, 1), seg.select(-1, 2), seg.select(-1, 3));
    let (px, pz) = (points.select(-1, 0).unsqueeze(-1).detach(), points.select(-1, 1).unsqueeze(-1).detach());
    let (dx, dz) = (&x1 - &x0, &z1 - &z0);
    let straddles = z0.gt_tensor(&pz).logical_xor(&z1.gt_tensor(&pz));
    let dz_safe = dz.where_self(&dz.abs().gt(1e-12), &Tensor::full([1], 1e-12, (k, points.device())));
    let x_cross = (&pz - &z0) * &dx / &dz_safe + &x0;
    let crosses = straddles.logical_and(&px.lt_tensor(&x_cross)).logical_and(&edges.valid.unsqueeze(1));
    crosses.to_kind(Kind::Int64).sum_dim_intlist(-1, false, Kind::Int64).remainder(2).eq(1)
}

/// From each point `[B, P, 2]` (x, z metres) to the nearest point of its room's outline:
/// the vector `[B, P, 2]` (metres; the way to the wall) and the signed distance `[B, P]`
/// ([`signed_edge_distance`]: positive on the floor, negative behind the wall).
pub fn nearest_outline_points(points: &Tensor, edges: &FloorEdges) -> (Tensor, Tensor) {
    let (off, dist) = edge_offsets(points, edges);
    let (nearest, which) = dist.min_dim(-1, true); // [B, P, 1]
    let e = off.size()[3];
    let to_wall = -off.gather(2, &which.unsqueeze(-1).expand([-1, -1, 1, e], false), false).squeeze_dim(2);
    let nearest = nearest.squeeze_dim(-1);
    let inside = inside_outline(points, edges);
    (to_wall, nearest.where_self(&inside, &nearest.neg()))
}

/// How far (metres) each point `[B, P, 2]` lies outside its room's floor `[B, P]`
/// (0 inside): [`signed_edge_distance`] where it is negative.
pub fn outside_distance(points: &Tensor, edges: &FloorEdges) -> Tensor {
    let d = signed_edge_distance(points, edges);
    d.neg().where_self(&d.lt(0.0), &d.zeros_like())
}

/// The midpoint of each box's back edge (local −z) `[B, slots, 2]` (x, z; metres) of a
/// layout tensor `x`: where [`hierrel_scene::metrics::signed_back_gap`] measures a
/// piece's distance to its wall.
fn back_midpoints(x: &Tensor, bounds: &Bounds) -> Tensor {
    let c = footprint_corners(x, &metric_boxes(x, bounds)); // [B, S, 4, 2]: (−,−), (+,−), …
    (c.select(-2, 0) + c.select(-2, 1)) * 0.5
}

/// The signed back gap `[B, slots]` (metres, positive on the floor) of every box of `x`
/// to its room's outline, as [`hierrel_scene::metrics::signed_back_gap`] measures it.
pub fn signed_back_gaps(x: &Tensor, edges: &FloorEdges, bounds: &Bounds) -> Tensor {
    let back = back_midpoints(x, bounds);
    let (b, s) = (back.size()[0], back.size()[1]);
    signed_edge_distance(&back.view([b, s, 2]), edges)
}

/// Which signed back gaps (metres, [`signed_back_gaps`]) stand a piece against its wall,
/// as the wall-adherence metric counts it: at most [`WALL_DISTANCE_M`] in front of the
/// outline and at most [`WALL_BEHIND_TOL_M`] behind it (bool, the gaps' shape).
pub fn against_wall(gaps: &Tensor) -> Tensor {
    gaps.ge(-WALL_BEHIND_TOL_M).logical_and(&gaps.le(WALL_DISTANCE_M))
}

/// The wall-contact term on `x̄0` (`losses.wall`): per room, over its real objects whose
/// ground-truth back stands against a wall (`x0`'s signed back gap within
/// [`WALL_DISTANCE_M`] of the outline, at most [`WALL_BEHIND_TOL_M`] behind it: the
/// wall-adherence metric's test), the mean absolute difference (metres) between `x̄0`'s
/// signed back gap and the ground truth's, times the room's weight `[B]`; mean over
/// rooms (a room without such objects counts 0). The diffusion loss charges a wall
/// piece's position as one of 8 box numbers in normalised units averaged over every
/// slot; this term charges the one distance the data holds exactly, in metres, and is
/// two-sided (a gap and a piece through the wall cost alike), so unlike the one-sided
/// out-of-floor term it has no margin to learn. Only the position channels take its
/// gradient: a piece meets its wall by moving, not by growing or turning. 0 on the
/// ground truth.
pub fn wall_contact_loss(
    x0_hat: &Tensor,
    x0: &Tensor,
    real: &Tensor,
    edges: &FloorEdges,
    weight: &Tensor,
    bounds: &Bounds,
) -> Tensor {
    let k = x0_hat.kind();
    let want = tch::no_grad(|| signed_back_gaps(&x0.to_kind(k), edges, bounds));
    let contact = tch::no_grad(|| against_wall(&want).logical_and(&real.to_kind(Kind::Bool)).to_kind(k));
    // Only the position takes the gradient: charged through the size and the yaw, the
    // term closes a gap by deepening the box or turning it (a TV stand's depth grew from
    // 0.20 to 0.29 m at 2 k steps) instead of moving it to its wall.
    let d = x0_hat.size()[2];
    let moved_only = Tensor::cat(&[x0_hat.narrow(-1, 0, 3), x0_hat.narrow(-1, 3, d - 3).detach()], -1);
    let miss = (signed_back_gaps(&moved_only, edges, bounds) - &want).abs() * &contact;
    let per_room = miss.sum_dim_intlist(-1, false, k) / contact.sum_dim_intlist(-1, false, k).clamp_min(1.0);
    (per_room * weight.to_kind(k)).mean(k)
}

/// The out-of-floor term on `x̄0`: per room, the mean over its real objects (`real
/// [B, slots]`) of the mean distance by which their four footprint corners lie
/// outside the floor (metres), times the room's weight (`weight [B]`: the trainer's
/// `ᾱ_t^power`, `losses.floor_alpha_bar_power`, by the x0 balance where configured);
/// mean over rooms. The data's objects stand inside their floors, so the term is 0 on
/// the ground truth. A power above 1 keeps the term to nearly clean steps: at mid noise
/// `x̄0` is close to the posterior mean of the layout, and keeping a mean's corners
/// inside the floor teaches the model to shrink the layout towards the room's centre.
pub fn out_of_floor_loss(
    x0_hat: &Tensor,
    real: &Tensor,
    edges: &FloorEdges,
    weight: &Tensor,
    bounds: &Bounds,
) -> Tensor {
    let k = x0_hat.kind();
    let corners = footprint_corners(x0_hat, &metric_boxes(x0_hat, bounds)); // [B, S, 4, 2]
    let (b, s) = (corners.size()[0], corners.size()[1]);
    let out = outside_distance(&corners.view([b, s * 4, 2]), edges).view([b, s, 4]).mean_dim(-1, false, k);
    let real = real.to_kind(k);
    let per_room = (out * &real).sum_dim_intlist(-1, false, k) / real.sum_dim_intlist(-1, false, k).clamp_min(1.0);
    (per_room * weight.to_kind(k)).mean(k)
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec2;

    #[test]
    fn l_shaped_mask_has_the_floor_area() {
        // An L of 4 × 4 minus a 2 × 2 corner: 12 m² of the 6.2² m² square (cells cut by
        // the 16 m outline may go either way: ± half a cell along it).
        let m = floor_mask(&l_floor(), RoomType::Bedroom);
        let cell = (6.2 / FLOOR_RES as f64).powi(2);
        let area = m.iter().filter(|v| **v == 1).count() as f64 * cell;
        assert!((area - 12.0).abs() < 0.8, "{area}");
        // The missing corner (+x, +z) is empty, the opposite one is floor.
        let at = |x: f64, z: f64| {
            let c = ((x + 3.1) / 6.2 * FLOOR_RES as f64) as usize;
            let r = ((z + 3.1) / 6.2 * FLOOR_RES as f64) as usize;
            m[r * FLOOR_RES + c]
        };
        assert_eq!(at(1.0, 1.0), 0);
        assert_eq!(at(-1.0, -1.0), 1);
    }

    /// A bedroom-like frame: object centres within ±2.5 m along x, −2 … 3 m along z.
    fn frame() -> FloorFrame {
        FloorFrame { bounds_xz: [-2.5, 2.5, -2.0, 3.0], half: 3.1 }
    }

    fn mask_tensor(floor: &[DVec2]) -> Tensor {
        let m = floor_mask(&FloorPlan::from_polygon(floor), RoomType::Bedroom);
        Tensor::from_slice(&m).to_kind(Kind::Float).view([1, 1, FLOOR_RES as i64, FLOOR_RES as i64])
    }

    #[test]
    fn extent_is_the_floor_box_in_slot_units() {
        // A 4 m (x) × 3 m (z) room from (−1, −1) to (3, 2): in the frame's units x
        // maps −1 → −0.4, 3 → 1.2; z maps −1 → −0.6, 2 → 0.6 (± a mask cell, 0.097 m,
        // i.e. 0.04 units).
        let rect = [DVec2::new(-1.0, -1.0), DVec2::new(3.0, -1.0), DVec2::new(3.0, 2.0), DVec2::new(-1.0, 2.0)];
        let vs = nn::VarStore::new(tch::Device::Cpu);
        let enc = FloorEncoder::new(vs.root(), 24, 40, frame(), false, None);
        let e = Vec::<f32>::try_from(enc.extent(&mask_tensor(&rect)).view([-1])).expect("extent as floats");
        for (got, want) in e.iter().zip([-0.4f32, 1.2, -0.6, 0.6]) {
            assert!((got - want).abs() < 0.045, "{e:?}");
        }
        // No floor at all: the whole ±3.1 m square.
        let empty = Tensor::zeros([1, 1, 64, 64], (Kind::Float, tch::Device::Cpu));
        let e = Vec::<f32>::try_from(enc.extent(&empty).view([-1])).expect("extent as floats");
        assert!(
            (e[0] - (-3.1 + 2.5) / 2.5 + 1.0).abs() < 1e-5 && (e[3] - ((3.1 + 2.0) / 2.5 - 1.0)).abs() < 1e-5,
            "{e:?}"
        );
    }

    /// The floor encoder's input for one floor polygon.
    fn input(floor: &[DVec2]) -> FloorInput {
        let outline = FloorEdges::outline_of(&FloorPlan::from_polygon(floor));
        FloorInput { masks: mask_tensor(floor), outlines: FloorEdges::new(&[&outline], Device::Cpu) }
    }

    /// Sets the encoder's zero-initialised last layers to small random values.
    fn wake(vs: &nn::VarStore) {
        tch::no_grad(|| {
            for (name, mut v) in vs.variables() {
                if name.starts_with("slot1") || name.starts_with("proj") {
                    v.copy_(&(v.randn_like() * 0.1));
                }
            }
        });
    }

    #[test]
    fn slot_context_depends_on_where_the_slot_is() {
        let rect = [DVec2::new(-1.0, -1.0), DVec2::new(3.0, -1.0), DVec2::new(3.0, 2.0), DVec2::new(-1.0, 2.0)];
        for walls_exact in [false, true] {
            let vs = nn::VarStore::new(tch::Device::Cpu);
            let enc = FloorEncoder::new(vs.root(), 24, 40, frame(), walls_exact, None);
            // Zero-initialised outputs: a new encoder is "no context" …
            let x = Tensor::zeros([1, 3, 10], (Kind::Float, tch::Device::Cpu));
            let _ = x.get(0).get(1).get(0).fill_(0.9);
            let _ = x.get(0).get(2).get(2).fill_(-0.9);
            let c = enc.forward(&input(&rect), &x);
            assert_eq!(c.global.size(), vec![1, 24]);
            assert_eq!(c.slots.size(), vec![1, 3, 40]);
            assert_eq!(c.slots.abs().max().double_value(&[]), 0.0);
            // … and once the last layers are not zero, slots at different places (one
            // inside the floor, one beyond its −z wall) get different contexts.
            wake(&vs);
            let c = enc.forward(&input(&rect), &x);
            let s = c.slots.get(0);
            assert!((s.get(0) - s.get(1)).abs().max().double_value(&[]) > 1e-4);
            assert!((s.get(0) - s.get(2)).abs().max().double_value(&[]) > 1e-4);
            assert!(c.global.abs().max().double_value(&[]) > 0.0);
        }
    }

    #[test]
    fn exact_walls_see_a_wall_moved_within_a_mask_cell() {
        // The +x wall at 1.025 m or 1.05 m: the same mask (cells of 9.7 cm, the nearest
        // centres at 1.017 and 1.114 m), so the version-3 encoder cannot tell the rooms
        // apart; the version-4 one reads the wall from the outline and can.
        let room = |w: f64| [DVec2::new(-1.0, -1.0), DVec2::new(w, -1.0), DVec2::new(w, 2.0), DVec2::new(-1.0, 2.0)];
        let (a, b) = (room(1.025), room(1.05));
        assert!(mask_tensor(&a).equal(&mask_tensor(&b)));
        let x = Tensor::zeros([1, 2, 10], (Kind::Float, tch::Device::Cpu));
        let _ = x.get(0).get(1).get(0).fill_(0.3);
        for (walls_exact, differ) in [(false, false), (true, true)] {
            let vs = nn::VarStore::new(tch::Device::Cpu);
            let enc = FloorEncoder::new(vs.root(), 24, 40, frame(), walls_exact, None);
            wake(&vs);
            let d =
                (enc.forward(&input(&a), &x).slots - enc.forward(&input(&b), &x).slots).abs().max().double_value(&[]);
            assert_eq!(d > 1e-6, differ, "walls_exact {walls_exact}: {d}");
        }
        // The exact extent, in the frame's units (x: −1 → −0.4, 1.05 → 0.42; z: −1 →
        // −0.6, 2 → 0.6).
        let vs = nn::VarStore::new(tch::Device::Cpu);
        let enc = FloorEncoder::new(vs.root(), 24, 40, frame(), true, None);
        let e = Vec::<f32>::try_from(enc.outline_extent(&input(&b).outlines).view([-1])).expect("extent as floats");
        for (got, want) in e.iter().zip([-0.4f32, 0.42, -0.6, 0.6]) {
            assert!((got - want).abs() < 1e-5, "{e:?}");
        }
    }

    #[test]
    fn nearest_outline_points_give_the_way_to_the_wall_of_an_l() {
        // The 4 × 4 m L without its (+x, +z) quarter: (1, −0.2) is 0.2 m in front of the
        // notch's z = 0 edge, (1, 0.3) in the notch 0.3 m behind it, (−1.5, 0.5) 0.5 m
        // from the x = −2 wall.
        let l = FloorEdges::outline_of(&l_floor());
        let edges = FloorEdges::new(&[&l], Device::Cpu);
        let pts = Tensor::from_slice(&[1.0f32, -0.2, 1.0, 0.3, -1.5, 0.5]).view([1, 3, 2]);
        let (to_wall, signed) = nearest_outline_points(&pts, &edges);
        let v = Vec::<f32>::try_from(to_wall.view([-1])).expect("vectors");
        for (got, w) in v.iter().zip([0.0f32, 0.2, 0.0, -0.3, -0.5, 0.0]) {
            assert!((got - w).abs() < 1e-5, "{v:?}");
        }
        let d = Vec::<f32>::try_from(signed.view([-1])).expect("distances");
        for (got, w) in d.iter().zip([0.2f32, -0.3, 0.5]) {
            assert!((got - w).abs() < 1e-5, "{d:?}");
        }
        // The same signed distances as the out-of-floor term's.
        assert!(signed_edge_distance(&pts, &edges).allclose(&signed, 1e-6, 1e-6, false));
    }

    #[test]
    fn back_edges_tell_a_piece_facing_its_wall_from_one_backing_onto_it() {
        // A box 0.3 m from the +x wall of a square, turned by 0 or by 180°: the same
        // centre, so the version-4 encoder gives both the same context; with back edges
        // one reads where each back edge is and tells them apart.
        let square = [DVec2::new(-2.0, -2.0), DVec2::new(2.0, -2.0), DVec2::new(2.0, 2.0), DVec2::new(-2.0, 2.0)];
        let bounds = Bounds {
            translations: [-2.5, 0.0, -2.0, 2.5, 3.0, 3.0],
            sizes: [0.05, 0.05, 0.05, 1.0, 1.5, 1.0],
            angles: [-std::f32::consts::PI, std::f32::consts::PI],
            features: [-1.0, 1.0],
        };
        let slot = |cos: f32, sin: f32| {
            let x = Tensor::zeros([1, 1, 10], (Kind::Float, tch::Device::Cpu));
            let _ = x.get(0).get(0).get(0).fill_(0.68); // x = 1.7 m
            let _ = x.get(0).get(0).get(2).fill_(-0.2); // z = 0.0 m
            let _ = x.get(0).get(0).get(6).fill_(cos as f64);
            let _ = x.get(0).get(0).get(7).fill_(sin as f64);
            x
        };
        let (facing, backing) = (slot(0.0, 1.0), slot(0.0, -1.0));
        for (backs, differ) in [(None, false), (Some(bounds.clone()), true)] {
            let vs = nn::VarStore::new(tch::Device::Cpu);
            let enc = FloorEncoder::new(vs.root(), 24, 40, frame(), true, backs);
            wake(&vs);
            let d = (enc.forward(&input(&square), &facing).slots - enc.forward(&input(&square), &backing).slots)
                .abs()
                .max()
                .double_value(&[]);
            assert_eq!(d > 1e-6, differ, "backs {differ}: {d}");
        }
        let back = back_midpoints(&backing, &bounds);
        let (to_wall, signed) = nearest_outline_points(
            &back,
            &FloorEdges::new(&[&FloorEdges::outline_of(&FloorPlan::from_polygon(&square))], Device::Cpu),
        );
        // Half depth 0.525 m toward +x: the back at 2.225 m, 0.225 m through the wall.
        let v = Vec::<f32>::try_from(to_wall.view([-1])).expect("vector");
        assert!((v[0] + 0.225).abs() < 1e-4 && v[1].abs() < 1e-4, "{v:?}");
        assert!((signed.double_value(&[0, 0]) + 0.225).abs() < 1e-4);
    }

    #[test]
    fn wall_distances_follow_the_outline_of_an_l() {
        // The 4 × 4 m L without its (+x, +z) quarter: from (1, −1) the notch's z = 0
        // edge is 1 m ahead along +z; from (−1, 1) its x = 0 edge 1 m along +x; from
        // (1, 1), in the notch, the floor's edges lie behind (−x, −z) and nothing ahead.
        let far = 6.2;
        let l = FloorEdges::outline_of(&l_floor());
        let edges = FloorEdges::new(&[&l], Device::Cpu);
        let pts = Tensor::from_slice(&[1.0f32, -1.0, -1.0, 1.0, 1.0, 1.0]).view([1, 3, 2]);
        let (d, on) = wall_distances(&pts, &edges, far);
        let d = Vec::<f32>::try_from(d.view([-1])).expect("distances");
        let want = [3.0, 1.0, 1.0, 1.0, 1.0, 1.0, 3.0, 1.0, 1.0, far as f32, 1.0, far as f32];
        for (got, w) in d.iter().zip(want) {
            assert!((got - w).abs() < 1e-5, "{d:?}");
        }
        assert_eq!(Vec::<bool>::try_from(on.view([-1])).expect("flags"), vec![true, true, false]);
        // A floor mesh (the square split on its diagonal into two triangles): the
        // shared diagonal is no wall, so the outline's distances are the square's.
        let tri = |p: [[f32; 2]; 3]| p.to_vec();
        let mesh = FloorPlan {
            polygons: vec![tri([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0]]), tri([[-1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])],
        };
        let o = FloorEdges::outline_of(&mesh);
        assert_eq!(o.len(), 4, "{o:?}");
        let (d, on) = wall_distances(
            &Tensor::from_slice(&[0.5f32, 0.0]).view([1, 1, 2]),
            &FloorEdges::new(&[&o], Device::Cpu),
            far,
        );
        let d = Vec::<f32>::try_from(d.view([-1])).expect("distances");
        for (got, w) in d.iter().zip([1.5f32, 0.5, 1.0, 1.0]) {
            assert!((got - w).abs() < 1e-5, "{d:?}");
        }
        assert!(bool::try_from(on.view([-1]).get(0)).expect("flag"));
    }

    fn l_floor() -> FloorPlan {
        FloorPlan::l_shape(2.0)
    }

    #[test]
    fn outside_distance_of_an_l_shaped_floor() {
        // Two rooms in one batch: the L (6 edges) and a 1 m square (4, padded to 6).
        let l = FloorEdges::segments_of(&l_floor());
        let sq = FloorEdges::segments_of(&FloorPlan::rectangle(DVec2::new(-0.5, -0.5), DVec2::new(0.5, 0.5)));
        let edges = FloorEdges::new(&[&l, &sq], Device::Cpu);
        let pts = Tensor::from_slice(&[
            0.5f64, -1.0, 1.0, 1.0, 3.0, -1.0, -2.5, 2.5, 0.0, 0.0, 1.5, 0.0, 0.0, -2.0, 0.0, 0.0,
        ])
        .view([2, 4, 2]);
        let d = Vec::<f64>::try_from(outside_distance(&pts, &edges).view([-1])).expect("distances as floats");
        // L: inside; in the missing corner (1 m from both inner edges); 1 m past x = 2;
        // 0.5√2 past the (−2, 2) corner. Square: centre; 1 m past x = 0.5; 1.5 m past z = −0.5; centre.
        let want = [0.0, 1.0, 1.0, 0.5f64.sqrt(), 0.0, 1.0, 1.5, 0.0];
        for (g, w) in d.iter().zip(want) {
            assert!((g - w).abs() < 1e-6, "{d:?}");
        }
    }

    #[test]
    fn outside_distance_gradient_matches_finite_differences() {
        let l = FloorEdges::segments_of(&l_floor());
        let edges = FloorEdges::new(&[&l], Device::Cpu);
        let p0 = [1.3f64, 0.7, 2.4, -1.1, -2.3, 2.6];
        let pts = Tensor::from_slice(&p0).view([1, 3, 2]).set_requires_grad(true);
        outside_distance(&pts, &edges).sum(Kind::Double).backward();
        let g = Vec::<f64>::try_from(pts.grad().view([-1])).expect("gradient as floats");
        let h = 1e-6;
        for k in 0..p0.len() {
            let f = |dv: f64| {
                let mut q = p0;
                q[k] += dv;
                outside_distance(&Tensor::from_slice(&q).view([1, 3, 2]), &edges).sum(Kind::Double).double_value(&[])
            };
            let fd = (f(h) - f(-h)) / (2.0 * h);
            assert!((fd - g[k]).abs() < 1e-5, "coordinate {k}: analytic {} vs finite difference {fd}", g[k]);
        }
        // Pointing back towards the floor: (1.3, 0.7) is nearest the inner edge z = 0.
        assert!(g[1] > 0.99 && g[0].abs() < 1e-9, "{g:?}");
    }

    #[test]
    fn out_of_floor_loss_counts_real_objects_past_the_wall() {
        // A 4 × 4 m room; a 1 m box centred 1.8 m right of the centre sticks 0.3 m
        // through the x = 2 wall with two of its four corners: 0.15 m on average.
        let bounds = Bounds {
            translations: [-2.0, 0.0, -2.0, 2.0, 1.0, 2.0],
            sizes: [0.1, 0.1, 0.1, 1.0, 1.0, 1.0],
            angles: [-3.2, 3.2],
            features: [0.0, 1.0],
        };
        let half = 2.0 * (0.5 - 0.1) / 0.9 - 1.0;
        let slot = |x: f64| [x, 0.0, 0.0, half, half, half, 1.0, 0.0];
        let mut v = Vec::new();
        v.extend(slot(0.9)); // real, 1.8 m
        v.extend(slot(5.0)); // not real: far outside, must not count
        let x = Tensor::from_slice(&v).view([1, 2, 8]);
        let real = Tensor::from_slice(&[true, false]).view([1, 2]);
        let sq = FloorEdges::segments_of(&FloorPlan::rectangle(DVec2::new(-2.0, -2.0), DVec2::new(2.0, 2.0)));
        let edges = FloorEdges::new(&[&sq], Device::Cpu);
        let ab = Tensor::from_slice(&[1.0f64]);
        let l = out_of_floor_loss(&x, &real, &edges, &ab, &bounds).double_value(&[]);
        assert!((l - 0.15).abs() < 1e-5, "{l}");
        // Inside the room: nothing; at a room weight of 0.5: half.
        let inside = Tensor::from_slice(&[0.0f64, 0.0, 0.0, half, half, half, 1.0, 0.0]).view([1, 1, 8]);
        let real1 = Tensor::from_slice(&[true]).view([1, 1]);
        assert!(out_of_floor_loss(&inside, &real1, &edges, &ab, &bounds).double_value(&[]).abs() < 1e-9);
        let half_ab = Tensor::from_slice(&[0.5f64]);
        let l2 = out_of_floor_loss(&x, &real, &edges, &half_ab, &bounds).double_value(&[]);
        assert!((l2 - 0.075).abs() < 1e-5, "{l2}");
        // The trainer's ᾱ_t^3 (losses.floor_alpha_bar_power = 3) at ᾱ = 0.5: an eighth.
        let l3 = out_of_floor_loss(&x, &real, &edges, &half_ab.pow_tensor_scalar(3.0), &bounds).double_value(&[]);
        assert!((l3 - 0.15 / 8.0).abs() < 1e-5, "{l3}");
    }

    /// Synthetic living rooms under their four quarter turns: the tensor back gaps of
    /// the encoded entries are the wall metric's (`metrics::signed_back_gap`) of the
    /// turned rooms' objects, and the wall-contact term is 0 on the data and charges a
    /// wall piece pushed off its wall by the distance moved.
    #[test]
    fn back_gaps_are_the_wall_metrics_and_the_wall_term_charges_a_moved_piece() {
        use crate::tensors::TensorDataset;
        use hierrel_data::dataset::{rotate_quarter, SlotLayout};
        use hierrel_data::future::shipped_extent_table;
        use hierrel_data::synth::{synthesize, SynthConfig};
        use hierrel_scene::metrics::signed_back_gap;
        let table = shipped_extent_table().expect("table");
        let set =
            synthesize(&SynthConfig { room: RoomType::LivingRoom, count: 4, seed: 5, test_fraction: 0.0 }, &table)
                .expect("synth");
        let scenes: Vec<&hierrel_scene::Scene> = set.scenes.iter().collect();
        let bounds = Bounds::from_scenes(scenes.iter().copied(), true).expect("bounds");
        let ds = TensorDataset::from_scenes(&scenes, SlotLayout::new(RoomType::LivingRoom), bounds.clone(), true)
            .expect("encode");
        let entries: Vec<usize> = (0..ds.len()).collect();
        let turned: Vec<hierrel_scene::Scene> =
            entries.iter().map(|&e| rotate_quarter(scenes[e / 4], (e % 4) as i32)).collect();
        let outlines: Vec<Vec<[f32; 4]>> = turned.iter().map(|s| FloorEdges::outline_of(&s.floor)).collect();
        let edges = FloorEdges::new(&outlines.iter().map(|o| o.as_slice()).collect::<Vec<_>>(), Device::Cpu);
        let b = ds.batch(&entries, Device::Cpu);
        let x = b.x.to_kind(Kind::Double);
        let gaps = signed_back_gaps(&x, &edges, &bounds);
        let mut contacts = 0;
        for (e, s) in turned.iter().enumerate() {
            let be = s.floor.boundary_edges();
            let mut want: Vec<f64> = s.objects.iter().map(|o| signed_back_gap(o, &s.floor, &be)).collect();
            let real = Vec::<bool>::try_from(b.mask.get(e as i64)).expect("mask");
            let row = Vec::<f64>::try_from(gaps.get(e as i64)).expect("gaps");
            let mut got: Vec<f64> = row.iter().zip(&real).filter(|(_, r)| **r).map(|(g, _)| *g).collect();
            want.sort_by(f64::total_cmp);
            got.sort_by(f64::total_cmp);
            assert_eq!(got.len(), want.len(), "entry {e}");
            for (g, w) in got.iter().zip(&want) {
                assert!((g - w).abs() < 2e-3, "entry {e}: {got:?} against {want:?}");
            }
            contacts += want.iter().filter(|g| (-WALL_BEHIND_TOL_M..=WALL_DISTANCE_M).contains(*g)).count();
        }
        assert!(contacts >= 8, "the rooms have wall pieces: {contacts}");
        let ones = Tensor::ones([ds.len() as i64], (Kind::Double, Device::Cpu));
        let on_data = wall_contact_loss(&x, &x, &b.mask, &edges, &ones, &bounds).double_value(&[]);
        assert!(on_data.abs() < 1e-9, "{on_data}");
        // Entry 0: its first wall piece moved 0.3 m along its front axis (away from the
        // wall): the term's room mean is 0.3 / (its wall pieces) in that entry alone.
        let s0 = &turned[0];
        let be = s0.floor.boundary_edges();
        let n0 = s0
            .objects
            .iter()
            .filter(|o| (-WALL_BEHIND_TOL_M..=WALL_DISTANCE_M).contains(&signed_back_gap(o, &s0.floor, &be)))
            .count();
        let real0 = Vec::<bool>::try_from(b.mask.get(0)).expect("mask");
        let g0 = Vec::<f64>::try_from(gaps.get(0)).expect("gaps");
        let slot = (0..real0.len())
            .find(|&k| real0[k] && (-WALL_BEHIND_TOL_M..=WALL_DISTANCE_M).contains(&g0[k]))
            .expect("a wall piece");
        let moved = x.copy();
        let (c, sn) = (x.double_value(&[0, slot as i64, 6]), x.double_value(&[0, slot as i64, 7]));
        let norm = (c * c + sn * sn).sqrt();
        let tb = bounds.translations; // lo x, y, z, hi x, y, z
        let step = |k: usize, metres: f64| metres / (0.5 * (tb[k + 3] - tb[k]) as f64);
        // Local z axis (front) = (sin, cos) in (x, z).
        let _ = moved.get(0).get(slot as i64).get(0).g_add_scalar_(step(0, 0.3 * sn / norm));
        let _ = moved.get(0).get(slot as i64).get(2).g_add_scalar_(step(2, 0.3 * c / norm));
        let l = wall_contact_loss(&moved, &x, &b.mask, &edges, &ones, &bounds).double_value(&[]);
        let want = 0.3 / n0 as f64 / ds.len() as f64;
        assert!((l - want).abs() < 0.02 * want, "{l} against {want} ({n0} wall pieces)");
        // The gradient reaches the moved piece's position (x, z), never its size or yaw.
        let probe = moved.detach().set_requires_grad(true);
        wall_contact_loss(&probe, &x, &b.mask, &edges, &ones, &bounds).backward();
        let g = probe.grad().get(0).get(slot as i64);
        let g = Vec::<f64>::try_from(g.narrow(0, 0, 8)).expect("grad");
        assert!(g[0].abs() + g[2].abs() > 1e-3, "{g:?}");
        assert!(g[3..].iter().all(|v| *v == 0.0), "size or yaw charged: {g:?}");
    }
}
