//! The relationship losses: every ground-truth triplet rebuilt from a layout tensor
//! (`[B, slots, dim]`, normalised as in [`hierrel_data::dataset`]) by its vertex
//! references, for the ground truth `x0` and the denoised `x̄0` alike, then compared
//! by soft IoU of their renders ([`crate::raster`]).
//!
//! A [`TripletBatch`] flattens the triplets of the rooms of a batch into one
//! index into a *vertex bank* per triangle vertex: the bank holds every slot's
//! centroid, every slot's four footprint corners, every region's four rectangle
//! corners (min/max over its members' centroids ± its stored padding) and every
//! virtual apex, all computed from the layout tensor, so one `index_select` builds
//! all triangles and gradients flow to positions, sizes and angles. Only real
//! triplets are listed: empty slots never enter the loss.

use crate::exact_iou::exact_mse;
use crate::raster::{centered, soft_iou_loss, soft_mse};
use crate::tensors::{footprint_corners, metric_boxes};
pub use hierrel_config::losses::{IouMethod, LossForm, RelationLossConfig};
use hierrel_data::dataset::Bounds;
use hierrel_relations::triplet::{Kind as TKind, Vertex};
use hierrel_relations::RoomTriplets;
use tch::{Device, Kind, Tensor};

/// The triplets of one batch as bank indices.
#[derive(Debug)]
pub struct TripletBatch {
    slots: i64,
    /// Regions: room index, member mask `[R, slots]`, padding `[R, 2]`.
    region_room: Tensor,
    region_mask: Tensor,
    region_pad: Tensor,
    /// Crossing vertices: corner indices (a from, a to, b from, b to) into the
    /// bank's corner part.
    cross: Tensor,
    /// Virtual apexes: (room, a, b, left).
    virt: Tensor,
    /// O2R triangles: vertex bank indices `[T, 3]` (int64).
    pub o2r: Tensor,
    /// O2O triangles: vertex bank indices `[T, 3]` (int64).
    pub o2o: Tensor,
    /// C2C triangles: vertex bank indices `[T, 3]` (int64).
    pub c2c: Tensor,
    /// Per kind: the batch room of each triangle `[T]`.
    pub rooms: [Tensor; 3],
    n_regions: i64,
}

impl TripletBatch {
    /// Builds the batch for `rooms[i]` in slot `i`, whose layout is the extracted room
    /// turned by `quarter_turns[i]` quarter turns ([`hierrel_data::dataset::rotate_quarter`],
    /// the 90° augmentation; missing entries count as 0). A region's rectangle is
    /// rebuilt axis-aligned in the turned frame, so its corner labels, given in the
    /// frame of extraction, move round by the turns (`c → (c + 4 − k) % 4`) and an
    /// odd turn swaps its padded axes; object corners turn with their objects.
    pub fn new(rooms: &[&RoomTriplets], quarter_turns: &[u8], slots: usize, device: Device) -> Self {
        let s = slots as i64;
        let b = rooms.len() as i64;

        let corner_base = b * s;
        let region_base = corner_base + b * s * 4;
        let mut region_room = Vec::new();
        let mut region_mask = Vec::new();
        let mut region_pad = Vec::new();
        let mut region_offset = Vec::with_capacity(rooms.len());
        for (i, r) in rooms.iter().enumerate() {
            region_offset.push(region_room.len() as i64);
            for g in &r.regions {
                region_room.push(i as i64);
                let mut m = vec![0u8; slots];
                for &o in &g.members {
                    if (o as usize) < slots {
                        m[o as usize] = 1;
                    }
                }
                region_mask.extend(m);
                let p = if quarter_turns.get(i).copied().unwrap_or(0) % 2 == 1 { [g.pad[1], g.pad[0]] } else { g.pad };
                region_pad.extend(p);
            }
        }
        let n_regions = region_room.len() as i64;
        let corner_of = |i: i64, (o, c): (u16, u8)| (i * s + o as i64) * 4 + (c % 4) as i64;
        let crossing_ok =
            |a: &[(u16, u8); 2], b: &[(u16, u8); 2]| a.iter().chain(b.iter()).all(|&(o, _)| (o as i64) < s);
        let n_cross = rooms
            .iter()
            .flat_map(|r| r.triplets.iter().flat_map(|t| t.v.iter()))
            .filter(|v| matches!(v, Vertex::Crossing { a, b } if crossing_ok(a, b)))
            .count() as i64;
        let cross_base = region_base + n_regions * 4;
        let virt_base = cross_base + n_cross;
        // Crossings: the four corner indices (into the corner part of the bank) of
        // the ring segment and the edge it crosses.
        let mut cross: Vec<i64> = Vec::new();
        let mut virt: Vec<i64> = Vec::new();
        let mut lists: [Vec<i64>; 3] = [Vec::new(), Vec::new(), Vec::new()];
        let mut rooms_of: [Vec<i64>; 3] = [Vec::new(), Vec::new(), Vec::new()];
        for (i, r) in rooms.iter().enumerate() {
            let i64i = i as i64;
            let turns = quarter_turns.get(i).copied().unwrap_or(0) % 4;
            for t in &r.triplets {
                let mut idx = [0i64; 3];
                let mut ok = true;
                for (k, v) in t.v.iter().enumerate() {
                    idx[k] = match *v {
                        Vertex::Centroid(o) if (o as i64) < s => i64i * s + o as i64,
                        Vertex::Corner(o, c) if (o as i64) < s => {
                            corner_base + (i64i * s + o as i64) * 4 + (c % 4) as i64
                        }
                        Vertex::RegionCorner(g, c) if (g as usize) < r.regions.len() => {
                            region_base + (region_offset[i] + g as i64) * 4 + ((c % 4 + 4 - turns) % 4) as i64
                        }
                        Vertex::Virtual { a, b: bb, left } if (a as i64) < s && (bb as i64) < s => {
                            virt.extend([i64i, a as i64, bb as i64, left as i64]);
                            virt_base + (virt.len() as i64 / 4 - 1)
                        }
                        Vertex::Crossing { a, b: bb } if crossing_ok(&a, &bb) => {
                            cross.extend(a.iter().chain(bb.iter()).map(|&oc| corner_of(i64i, oc)));
                            cross_base + (cross.len() as i64 / 4 - 1)
                        }
                        _ => {
                            ok = false;
                            0
                        }
                    };
                }
                if ok {
                    let slot = match t.kind {
                        TKind::O2R => 0,
                        TKind::O2O => 1,
                        TKind::C2C => 2,
                    };
                    lists[slot].extend(idx);
                    rooms_of[slot].push(i64i);
                }
            }
        }
        let tens = |v: &Vec<i64>, cols: i64| Tensor::from_slice(v).view([-1, cols]).to_device(device);
        Self {
            slots: s,
            region_room: Tensor::from_slice(&region_room).to_kind(Kind::Int64).to_device(device),
            region_mask: Tensor::from_slice(&region_mask).view([n_regions, s]).to_kind(Kind::Bool).to_device(device),
            region_pad: Tensor::from_slice(&region_pad).view([n_regions, 2]).to_device(device),
            cross: tens(&cross, 4),
            virt: tens(&virt, 4),
            o2r: tens(&lists[0], 3),
            o2o: tens(&lists[1], 3),
            c2c: tens(&lists[2], 3),
            rooms: rooms_of.map(|r| Tensor::from_slice(&r).to_kind(Kind::Int64).to_device(device)),
            n_regions,
        }
    }

    /// The vertex bank of a layout tensor `[B, slots, dim]`, in metres.
    pub fn bank(&self, x: &Tensor, bounds: &Bounds) -> Tensor {
        let dev = x.device();
        let m = metric_boxes(x, bounds);
        let (px, pz) = (m.position.select(-1, 0), m.position.select(-1, 2));
        let centroids = Tensor::stack(&[&px, &pz], -1); // [B, S, 2]
        let corners = footprint_corners(x, &m);
        let mut parts = vec![centroids.reshape([-1, 2]), corners.reshape([-1, 2])];
        if self.n_regions > 0 {
            let pr = centroids.index_select(0, &self.region_room); // [R, S, 2]
            let m = self.region_mask.unsqueeze(-1);
            let big = Tensor::full([1], 1e6, (x.kind(), dev));
            let lo = pr.where_self(&m, &big).amin(&[1i64][..], false) - &self.region_pad.to_kind(x.kind());
            let hi = pr.where_self(&m, &(-&big)).amax(&[1i64][..], false) + &self.region_pad.to_kind(x.kind());
            let (lx, lz, hx2, hz2) = (lo.select(-1, 0), lo.select(-1, 1), hi.select(-1, 0), hi.select(-1, 1));
            let rc = Tensor::stack(
                &[
                    Tensor::stack(&[&lx, &lz], -1),
                    Tensor::stack(&[&hx2, &lz], -1),
                    Tensor::stack(&[&hx2, &hz2], -1),
                    Tensor::stack(&[&lx, &hz2], -1),
                ],
                1,
            ); // [R, 4, 2]
            parts.push(rc.reshape([-1, 2]));
        }
        if self.cross.size()[0] > 0 {
            let flat = corners.reshape([-1, 2]);
            let at = |k: i64| flat.index_select(0, &self.cross.select(1, k));
            parts.push(crossing_points(&at(0), &at(1), &at(2), &at(3)));
        }
        if self.virt.size()[0] > 0 {
            let flat = centroids.reshape([-1, 2]);
            let room = self.virt.select(1, 0);
            let a = flat.index_select(0, &(&room * self.slots + self.virt.select(1, 1)));
            let b = flat.index_select(0, &(&room * self.slots + self.virt.select(1, 2)));
            let d = &b - &a;
            let side = self.virt.select(1, 3).to_kind(x.kind()) * 2.0 - 1.0;
            let perp = Tensor::stack(&[-d.select(-1, 1), d.select(-1, 0)], -1) * side.unsqueeze(-1);
            parts.push((&a + &b) * 0.5 + perp * (3f64.sqrt() * 0.5));
        }
        Tensor::cat(&parts, 0)
    }

    /// Triangles `[T, 3, 2]` of one kind from a bank.
    pub fn triangles(&self, bank: &Tensor, kind: TKind) -> Tensor {
        let idx = match kind {
            TKind::O2R => &self.o2r,
            TKind::O2O => &self.o2o,
            TKind::C2C => &self.c2c,
        };
        bank.index_select(0, &idx.reshape([-1])).view([-1, 3, 2])
    }
}

/// [`hierrel_relations::triplet::crossing_point`] on tensors `[N, 2]`: where the line
/// `a`→`b` meets the line `c`→`d`, held to the segment `a`–`b`, the denominator
/// kept at least [`hierrel_relations::triplet::CROSSING_MIN_DENOM`] in size.
pub fn crossing_points(a: &Tensor, b: &Tensor, c: &Tensor, d: &Tensor) -> Tensor {
    use hierrel_relations::triplet::CROSSING_MIN_DENOM;
    let perp = |u: &Tensor, v: &Tensor| u.select(-1, 0) * v.select(-1, 1) - u.select(-1, 1) * v.select(-1, 0);
    let (r, sv) = (b - a, d - c);
    let den = perp(&r, &sv);
    let den = den.clamp_min(CROSSING_MIN_DENOM).where_self(&den.ge(0.0), &den.clamp_max(-CROSSING_MIN_DENOM));
    let t = (perp(&(c - a), &sv) / den).clamp(0.0, 1.0);
    a + r * t.unsqueeze(-1)
}

/// `pred` rotated about its centroid so that the edge longest in `gt` points the
/// same way in both (`[T, 3, 2]`).
pub fn rotation_aligned(pred: &Tensor, gt: &Tensor) -> Tensor {
    let edges = |t: &Tensor| {
        Tensor::stack(
            &[t.select(1, 1) - t.select(1, 0), t.select(1, 2) - t.select(1, 1), t.select(1, 0) - t.select(1, 2)],
            1,
        )
    };
    let (ge, pe) = (edges(gt), edges(pred));
    let k = ge.square().sum_dim_intlist(-1, false, gt.kind()).argmax(-1, true); // [T, 1]
    let pick = |e: &Tensor| e.gather(1, &k.unsqueeze(-1).expand([-1, 1, 2], false), false).squeeze_dim(1); // [T, 2]
    let (g, p) = (pick(&ge), pick(&pe));
    let ang = g.select(-1, 1).atan2(&g.select(-1, 0)) - p.select(-1, 1).atan2(&p.select(-1, 0));
    let (c, s) = (ang.cos().view([-1, 1]), ang.sin().view([-1, 1]));
    let ctr = pred.mean_dim(1, true, pred.kind());
    let d = pred - &ctr;
    let (dx, dy) = (d.select(-1, 0), d.select(-1, 1));
    Tensor::stack(&[&dx * &c - &dy * &s, &dx * &s + &dy * &c], -1) + ctr
}

/// Per triangle, the mean absolute change of the three vertex-to-vertex distances `[T]`.
fn pairwise_distances_change(pred: &Tensor, gt: &Tensor) -> Tensor {
    let lens = |t: &Tensor| {
        Tensor::stack(
            &[t.select(1, 1) - t.select(1, 0), t.select(1, 2) - t.select(1, 1), t.select(1, 0) - t.select(1, 2)],
            1,
        )
        .square()
        .sum_dim_intlist(-1, false, t.kind())
        .clamp_min(1e-12)
        .sqrt()
    };
    (lens(pred) - lens(gt)).abs().mean_dim(-1, false, pred.kind())
}

/// The three losses `[L_O2R, L_O2O, L_C2C]` between ground truth `x0` and `x̄0`,
/// unweighted by λ (each `1 − mean IoU` for the IoU form). `room_weights` (`[B]`)
/// scales each room's triangles (e.g. by `ᾱ_t`); the loss is the mean of the
/// weighted per-triangle terms.
pub fn relation_losses(
    batch: &TripletBatch,
    x0: &Tensor,
    x0_hat: &Tensor,
    bounds: &Bounds,
    cfg: &RelationLossConfig,
    room_weights: Option<&Tensor>,
) -> [Tensor; 3] {
    let extent = {
        let t = &bounds.translations;
        let s = &bounds.sizes;
        (t[3].abs().max(t[0].abs()).max(t[5].abs()).max(t[2].abs()) + s[3].max(s[5]) * 2.0) as f64
    };
    let gt = tch::no_grad(|| batch.bank(x0, bounds));
    let pr = batch.bank(x0_hat, bounds);
    let mut out = Vec::with_capacity(3);
    for kind in [TKind::O2R, TKind::O2O, TKind::C2C] {
        let (mut g, mut p) = (batch.triangles(&gt, kind), batch.triangles(&pr, kind));
        let n = g.size()[0];
        if n == 0 || cfg.weights()[kind as usize] == 0.0 {
            out.push(Tensor::zeros([], (x0.kind(), x0.device())));
            continue;
        }
        let relational = kind != TKind::O2R;
        let centred = relational && cfg.align_translation;
        if centred {
            (g, p) = (centered(&g), centered(&p));
        }
        if relational && cfg.align_rotation {
            p = rotation_aligned(&p, &g);
        }
        // Centred triangles fit in a smaller window: a room's largest triangle.
        let ext = if centred { extent * 0.75 } else { extent };
        let per_triangle = match (cfg.form, cfg.iou) {
            (LossForm::Iou, IouMethod::Raster) => soft_iou_loss(&p, &g, cfg.res, ext, cfg.sigma_ndc),
            (LossForm::Iou, IouMethod::Exact) => 1.0 - crate::exact_iou::triangle_iou(&p, &g),
            (LossForm::Mse, IouMethod::Raster) => soft_mse(&p, &g, cfg.res, ext, cfg.sigma_ndc),
            (LossForm::Mse, IouMethod::Exact) => exact_mse(&p, &g, ext),
            (LossForm::Pairwise, _) => pairwise_distances_change(&p, &g),
        };
        let weighted = match room_weights {
            Some(w) => per_triangle * w.to_kind(x0.kind()).index_select(0, &batch.rooms[kind as usize]),
            None => per_triangle,
        };
        out.push(weighted.mean(x0.kind()));
    }
    [out.remove(0), out.remove(0), out.remove(0)]
}

/// DiffuScene's collision term: the mean axis-aligned 3D IoU over pairs of real
/// objects (`real [B, slots]`, from the ground truth) in `x̄0`, each room weighted
/// by `weight [B]`: the trainer's `ᾱ_t`, so nearly clean layouts count most (by the
/// x0 balance with `losses.epsilon_balance_box_terms`).
pub fn box_collision_loss(x0_hat: &Tensor, real: &Tensor, weight: &Tensor, bounds: &Bounds) -> Tensor {
    let m = metric_boxes(x0_hat, bounds);
    let (lo, hi) = (&m.position - &m.half, &m.position + &m.half); // [B, S, 3]
    let inter = (hi.unsqueeze(2).minimum(&hi.unsqueeze(1)) - lo.unsqueeze(2).maximum(&lo.unsqueeze(1)))
        .clamp_min(0.0)
        .prod_dim_int(-1, false, x0_hat.kind()); // [B, S, S]
    let vol = (&m.half * 2.0).prod_dim_int(-1, false, x0_hat.kind()); // [B, S]
    let union = (vol.unsqueeze(2) + vol.unsqueeze(1) - &inter).clamp_min(1e-9);
    let s = real.size()[1];
    let upper = Tensor::ones([s, s], (Kind::Bool, x0_hat.device())).triu(1);
    let pairs = (real.unsqueeze(2).logical_and(&real.unsqueeze(1))).logical_and(&upper).to_kind(x0_hat.kind());
    let per_room = (inter / union * &pairs).sum_dim_intlist(&[1i64, 2][..], false, x0_hat.kind())
        / pairs.sum_dim_intlist(&[1i64, 2][..], false, x0_hat.kind()).clamp_min(1.0);
    (per_room * weight.to_kind(x0_hat.kind())).mean(x0_hat.kind())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tensors::TensorDataset;
    use hierrel_data::dataset::SlotLayout;
    use hierrel_data::future::shipped_extent_table;
    use hierrel_data::synth::{synthesize, SynthConfig};
    use hierrel_relations::triplet::Layout;
    use hierrel_relations::{extract, TripletConfig};
    use hierrel_scene::{RoomType, Scene};

    /// Mean absolute difference of the three vertex-to-vertex distances.
    fn pairwise_distance_loss(pred: &Tensor, gt: &Tensor) -> Tensor {
        pairwise_distances_change(pred, gt).mean(pred.kind())
    }

    /// Synthetic living rooms (each followed by its mirror image when `mirrors`, as the
    /// trainer lists them) encoded (with their quarter turns when `rotations`) and their
    /// extracted triplets.
    fn living_rooms(
        count: usize,
        seed: u64,
        rotations: bool,
        mirrors: bool,
    ) -> (Vec<Scene>, Bounds, TensorDataset, Vec<RoomTriplets>) {
        let table = shipped_extent_table().expect("table");
        let mut set = synthesize(&SynthConfig { room: RoomType::LivingRoom, count, seed, test_fraction: 0.0 }, &table)
            .expect("synth");
        set.scenes = hierrel_data::dataset::with_mirrors(set.scenes, mirrors);
        let scenes: Vec<&Scene> = set.scenes.iter().collect();
        let bounds = Bounds::from_scenes(scenes.iter().copied(), rotations).expect("bounds");
        let lay = SlotLayout::new(RoomType::LivingRoom);
        let ds = TensorDataset::from_scenes(&scenes, lay, bounds.clone(), rotations).expect("encode");
        let rts: Vec<RoomTriplets> = set.scenes.iter().map(|s| extract(s, &TripletConfig::default())).collect();
        (set.scenes, bounds, ds, rts)
    }

    /// Under the 90° augmentation, the triangles rebuilt from a turned room's tensor
    /// with the triplets extracted from the unturned room are the extracted triangles
    /// turned: region corners included (their labels move round with the turns).
    #[test]
    fn rebuilt_triangles_follow_the_quarter_turns() {
        rebuilt_triangles_are_the_extracted_ones_turned(false);
    }

    /// The same under the mirror augmentation: a mirrored room's triplets, extracted
    /// from it, rebuild its triangles in all four turns.
    #[test]
    fn rebuilt_triangles_of_mirrored_rooms_follow_the_quarter_turns() {
        rebuilt_triangles_are_the_extracted_ones_turned(true);
    }

    fn rebuilt_triangles_are_the_extracted_ones_turned(mirrors: bool) {
        let (scenes, bounds, ds, rts) = living_rooms(4, 3, true, mirrors);
        assert_eq!(ds.len(), scenes.len() * 4);
        if mirrors {
            assert!(scenes[1].id.ends_with(hierrel_data::dataset::MIRRORED_ID_SUFFIX));
        }
        let lay = ds.layout;
        let entries: Vec<usize> = (0..ds.len()).collect();
        let refs: Vec<&RoomTriplets> = entries.iter().map(|e| &rts[e / 4]).collect();
        let turns: Vec<u8> = entries.iter().map(|e| (e % 4) as u8).collect();
        let batch = TripletBatch::new(&refs, &turns, lay.slots, Device::Cpu);
        let x = ds.batch(&entries, Device::Cpu).x.to_kind(Kind::Double);
        let bank = batch.bank(&x, &bounds);
        let mut regions_seen = 0;
        for kind in [TKind::O2R, TKind::O2O, TKind::C2C] {
            let got: Vec<f64> = Vec::<f64>::try_from(batch.triangles(&bank, kind).reshape([-1])).expect("values");
            let mut expect = Vec::new();
            for e in &entries {
                let (rt, s, k) = (&rts[e / 4], &scenes[e / 4], (e % 4) as i32);
                let l = Layout::from_scene(s);
                let phi = k as f64 * std::f64::consts::FRAC_PI_2;
                let (sn, c) = (phi.sin().round(), phi.cos().round());
                for t in rt.of_kind(kind) {
                    regions_seen += t.v.iter().filter(|v| matches!(v, Vertex::RegionCorner(..))).count();
                    for p in l.triangle(t, &rt.regions) {
                        expect.extend([c * p.x + sn * p.y, -sn * p.x + c * p.y]);
                    }
                }
            }
            assert_eq!(got.len(), expect.len(), "{kind:?}");
            let err = got.iter().zip(&expect).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
            assert!(err < 2e-4, "{kind:?}: max error {err} m");
        }
        assert!(regions_seen > 0, "the rooms must have O2R triplets on region corners");
        let crossings = rts.iter().map(|r| r.counters.c2c_crossings).sum::<usize>();
        assert!(crossings > 0, "the rooms must have C2C crossing vertices");
    }

    /// The tensor crossing is the extraction's, and its gradient the finite difference.
    #[test]
    fn crossing_points_match_and_have_gradients() {
        use hierrel_relations::triplet::crossing_point;
        let pts = [[0.0, 0.0], [2.0, 1.0], [1.5, -0.5], [0.2, 1.3]];
        let dv = |p: [f64; 2]| glam::DVec2::new(p[0], p[1]);
        let expect = crossing_point(dv(pts[0]), dv(pts[1]), dv(pts[2]), dv(pts[3]));
        let flat: Vec<f64> = pts.iter().flatten().copied().collect();
        let f = |v: &Tensor| {
            let at = |k: i64| v.narrow(0, 2 * k, 2).view([1, 2]);
            crossing_points(&at(0), &at(1), &at(2), &at(3))
        };
        let x = Tensor::from_slice(&flat).set_requires_grad(true);
        let got = f(&x);
        assert!(
            (got.double_value(&[0, 0]) - expect.x).abs() < 1e-12
                && (got.double_value(&[0, 1]) - expect.y).abs() < 1e-12
        );
        (got.select(-1, 0) + got.select(-1, 1) * 2.0).sum(Kind::Double).backward();
        let grad: Vec<f64> = Vec::<f64>::try_from(x.grad()).expect("grad");
        for k in 0..8 {
            let h = 1e-6;
            let (mut a, mut b) = (flat.clone(), flat.clone());
            a[k] += h;
            b[k] -= h;
            let val = |v: &[f64]| {
                let p = f(&Tensor::from_slice(v));
                p.double_value(&[0, 0]) + 2.0 * p.double_value(&[0, 1])
            };
            let fd = (val(&a) - val(&b)) / (2.0 * h);
            assert!((fd - grad[k]).abs() < 1e-6, "{k}: {} vs {fd}", grad[k]);
        }
        // Parallel segments stay finite, on the first segment.
        let par = crossing_point(dv([0.0, 0.0]), dv([1.0, 0.0]), dv([0.0, 1.0]), dv([1.0, 1.0]));
        assert!(par.is_finite() && par.y == 0.0 && (0.0..=1.0).contains(&par.x));
    }

    #[test]
    fn rebuilt_triangles_match_the_extraction() {
        let (scenes, bounds, ds, rts) = living_rooms(6, 2, false, false);
        let lay = ds.layout;
        let refs: Vec<&RoomTriplets> = rts.iter().collect();
        let batch = TripletBatch::new(&refs, &[0; 6], lay.slots, Device::Cpu);
        let x = ds.batch(&[0, 1, 2, 3, 4, 5], Device::Cpu).x.to_kind(Kind::Double);
        let bank = batch.bank(&x, &bounds);
        for (kind, list) in [(TKind::O2R, &batch.o2r), (TKind::O2O, &batch.o2o), (TKind::C2C, &batch.c2c)] {
            let tri = batch.triangles(&bank, kind);
            let expect: Vec<f64> = rts
                .iter()
                .zip(&scenes)
                .flat_map(|(rt, s)| {
                    let l = Layout::from_scene(s);
                    rt.of_kind(kind)
                        .flat_map(move |t| l.triangle(t, &rt.regions))
                        .flat_map(|p| [p.x, p.y])
                        .collect::<Vec<_>>()
                })
                .collect();
            assert_eq!(tri.size()[0], list.size()[0]);
            let got: Vec<f64> = Vec::<f64>::try_from(tri.reshape([-1])).expect("values");
            assert_eq!(got.len(), expect.len());
            let err = got.iter().zip(&expect).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
            assert!(err < 2e-4, "{kind:?}: max error {err} m");
        }
        // Identical layouts: losses at their floor (soft edges only), and a shifted
        // prediction raises O2R (not centred) but not O2O/C2C (centred).
        let cfg = RelationLossConfig { res: 48, ..Default::default() };
        let same = relation_losses(&batch, &x, &x, &bounds, &cfg, None).map(|t| t.double_value(&[]));
        let shift = Tensor::zeros_like(&x);
        let _ = shift.narrow(-1, 0, 1).fill_(0.1);
        let moved = relation_losses(&batch, &x, &(&x + &shift), &bounds, &cfg, None).map(|t| t.double_value(&[]));
        assert!(moved[0] > same[0] + 0.05, "{moved:?} vs {same:?}");
        assert!((moved[1] - same[1]).abs() < 1e-6 && (moved[2] - same[2]).abs() < 1e-6, "{moved:?} vs {same:?}");
        // The exact IoU: 0 loss for identical layouts, same translation behaviour.
        let ex = RelationLossConfig { iou: IouMethod::Exact, ..Default::default() };
        let same = relation_losses(&batch, &x, &x, &bounds, &ex, None).map(|t| t.double_value(&[]));
        assert!(same.iter().all(|v| v.abs() < 1e-9), "{same:?}");
        let moved = relation_losses(&batch, &x, &(&x + &shift), &bounds, &ex, None).map(|t| t.double_value(&[]));
        assert!(moved[0] > 0.05 && moved[1].abs() < 1e-9 && moved[2].abs() < 1e-9, "{moved:?}");
        // Gradients reach the layout.
        let xh = (&x + Tensor::randn_like(&x) * 0.05).set_requires_grad(true);
        let l = relation_losses(&batch, &x, &xh, &bounds, &cfg, None);
        // Room weights scale each room's triangles: zero weights give zero losses.
        let zero =
            relation_losses(&batch, &x, &xh, &bounds, &cfg, Some(&Tensor::zeros([6], (Kind::Double, Device::Cpu))));
        assert!(zero.iter().all(|t| t.double_value(&[]) == 0.0));
        (&l[0] + &l[1] + &l[2]).backward();
        let g = xh.grad();
        assert!(g.abs().sum(Kind::Double).double_value(&[]) > 0.0);
        // Feature and class columns get no gradient from geometric losses.
        let cr = lay.class_range();
        assert_eq!(
            g.narrow(-1, cr.start as i64, (lay.dim() - cr.start) as i64).abs().sum(Kind::Double).double_value(&[]),
            0.0
        );
    }

    fn tri(v: &[f64]) -> Tensor {
        Tensor::from_slice(v).view([-1, 3, 2])
    }

    #[test]
    fn rotation_alignment_and_pairwise_distances() {
        let g = tri(&[0.0, 0.0, 2.0, 0.0, 0.5, 1.0]);
        // The same triangle turned by 40° about some point and moved.
        let (c, s) = (40f64.to_radians().cos(), 40f64.to_radians().sin());
        let v: Vec<f64> = [0.0, 0.0, 2.0, 0.0, 0.5, 1.0]
            .chunks(2)
            .flat_map(|p| [c * p[0] - s * p[1] + 3.0, s * p[0] + c * p[1] - 1.0])
            .collect();
        let p = tri(&v);
        let back = centered(&rotation_aligned(&p, &g));
        let err = (back - centered(&g)).abs().max().double_value(&[]);
        assert!(err < 1e-9, "{err}");
        assert!(pairwise_distance_loss(&p, &g).double_value(&[]) < 1e-9);
        let stretched = &g * 1.5;
        // Edge lengths 2, √1.25·… grow by half: mean change = 0.5 × mean length.
        let mean_len = (2.0 + 1.25f64.sqrt() + (2.25f64 + 1.0).sqrt()) / 3.0;
        let l = pairwise_distance_loss(&stretched, &g).double_value(&[]);
        assert!((l - 0.5 * mean_len).abs() < 1e-9, "{l}");
    }

    /// Finite differences for the pairwise loss, the rotation alignment (through the
    /// exact IoU) and DiffuScene's collision term.
    #[test]
    fn alternative_losses_have_correct_gradients() {
        let g = tri(&[0.0, 0.0, 2.0, 0.1, 0.5, 1.0]);
        let base = [0.1, -0.1, 1.8, 0.3, 0.7, 1.1];
        type Loss<'a> = Box<dyn Fn(&Tensor) -> Tensor + 'a>;
        let fns: [(&str, Loss); 2] = [
            ("pairwise", Box::new(|p: &Tensor| pairwise_distance_loss(p, &g))),
            (
                "rotation-aligned exact IoU",
                Box::new(|p: &Tensor| {
                    1.0 - crate::exact_iou::triangle_iou(&centered(&rotation_aligned(p, &g)), &centered(&g))
                        .mean(Kind::Double)
                }),
            ),
        ];
        for (name, f) in &fns {
            let x = tri(&base).set_requires_grad(true);
            f(&x).backward();
            let grad: Vec<f64> = Vec::<f64>::try_from(x.grad().reshape([-1])).expect("grad");
            for k in 0..6 {
                let h = 1e-6;
                let (mut a, mut b) = (base, base);
                a[k] += h;
                b[k] -= h;
                let fd = (f(&tri(&a)).double_value(&[]) - f(&tri(&b)).double_value(&[])) / (2.0 * h);
                assert!((fd - grad[k]).abs() < 1e-5 + 1e-4 * fd.abs(), "{name} {k}: {} vs {fd}", grad[k]);
            }
        }
        // Collision: two rooms of 3 slots; room 0 has two overlapping boxes, room 1 none.
        let bounds = Bounds {
            translations: [-2.0, 0.0, -2.0, 2.0, 2.0, 2.0],
            sizes: [0.1, 0.1, 0.1, 1.0, 1.0, 1.0],
            angles: [-3.15, 3.15],
            features: [-1.0, 1.0],
        };
        let mut v = vec![0.0f64; 2 * 3 * 8];
        let boxes =
            [[-0.1, 0.0, 0.0, 0.0, 0.0, 0.0], [0.1, 0.05, 0.1, 0.2, 0.0, -0.1], [0.9, 0.0, 0.9, -0.5, -0.5, -0.5]];
        for r in 0..2 {
            for (i, bx) in boxes.iter().enumerate() {
                let row = &mut v[(r * 3 + i) * 8..(r * 3 + i + 1) * 8];
                row[..6].copy_from_slice(bx);
                row[6] = 1.0;
                if r == 1 {
                    row[0] += i as f64 * 0.9 - 0.9;
                }
            }
        }
        let real = Tensor::from_slice(&[true, true, true, true, true, false]).view([2, 3]);
        let ab = Tensor::from_slice(&[1.0f64, 0.5]);
        let x = Tensor::from_slice(&v).view([2, 3, 8]);
        let l = box_collision_loss(&x, &real, &ab, &bounds).double_value(&[]);
        assert!(l > 0.01, "{l}");
        let per_room = |r: i64| {
            box_collision_loss(&x.narrow(0, r, 1), &real.narrow(0, r, 1), &ab.narrow(0, r, 1), &bounds)
                .double_value(&[])
        };
        assert!(per_room(1).abs() < 1e-12, "room 1 has no overlap: {}", per_room(1));
        let xg = x.copy().set_requires_grad(true);
        box_collision_loss(&xg, &real, &ab, &bounds).backward();
        let grad = xg.grad();
        let h = 1e-6;
        for (r, i, k) in [(0i64, 0i64, 0i64), (0, 1, 2), (0, 1, 3), (0, 0, 4)] {
            let bump = |d: f64| {
                let y = x.copy();
                let _ = y.get(r).get(i).get(k).g_add_scalar_(d);
                box_collision_loss(&y, &real, &ab, &bounds).double_value(&[])
            };
            let fd = (bump(h) - bump(-h)) / (2.0 * h);
            let an = grad.get(r).get(i).get(k).double_value(&[]);
            assert!((fd - an).abs() < 1e-5 + 1e-4 * fd.abs(), "slot {r},{i},{k}: {an} vs {fd}");
        }
    }
}
