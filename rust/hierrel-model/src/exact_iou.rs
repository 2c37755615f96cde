//! Exact IoU of triangle pairs by polygon clipping, batched and differentiable (our
//! own option beside the paper's rasterised soft IoU): the intersection of two
//! triangles is a convex polygon of at most six vertices, found by clipping one
//! triangle against the other's three edges (Sutherland–Hodgman) with fixed-size,
//! masked tensors, and measured by the shoelace formula. Gradients are exact almost
//! everywhere; no grid, so the cost does not grow with resolution.

use tch::{Kind, Tensor};

/// Capacity of the clipped polygon (a triangle clipped by a triangle has ≤ 6
/// vertices; the margin absorbs near-duplicate points on shared edges).
const CAP: i64 = 12;

fn cross2(a: &Tensor, b: &Tensor, p: &Tensor) -> Tensor {
    // z of (b − a) × (p − a); a, b: [N, 1, 2] or [N, M, 2], p: [N, M, 2].
    let ab = b - a;
    let ap = p - a;
    ab.select(-1, 0) * ap.select(-1, 1) - ab.select(-1, 1) * ap.select(-1, 0)
}

/// Signed area of triangles `[N, 3, 2]`.
pub fn signed_area(t: &Tensor) -> Tensor {
    cross2(&t.select(1, 0).unsqueeze(1), &t.select(1, 1).unsqueeze(1), &t.select(1, 2).unsqueeze(1)).squeeze_dim(1)
        * 0.5
}

/// The same triangles in counter-clockwise order.
pub fn ccw(t: &Tensor) -> Tensor {
    let flip = signed_area(t).lt(0.0).view([-1, 1, 1]);
    let swapped = Tensor::stack(&[t.select(1, 0), t.select(1, 2), t.select(1, 1)], 1);
    swapped.where_self(&flip, t)
}

/// Area of masked polygons `poly [N, M, 2]` with `count [N]` leading valid vertices.
fn polygon_area(poly: &Tensor, count: &Tensor) -> Tensor {
    let m = poly.size()[1];
    let idx = Tensor::arange(m, (Kind::Int64, poly.device())).unsqueeze(0); // [1, M]
    let cnt = count.unsqueeze(1).clamp_min(1);
    let next = (&idx + 1).remainder_tensor(&cnt); // [N, M]
    let nxt = poly.gather(1, &next.unsqueeze(-1).expand([-1, m, 2], false), false);
    let valid = idx.lt_tensor(&count.unsqueeze(1)).to_kind(poly.kind());
    let c = poly.select(-1, 0) * nxt.select(-1, 1) - poly.select(-1, 1) * nxt.select(-1, 0);
    (c * valid).sum_dim_intlist(1, false, poly.kind()) * 0.5
}

/// Intersection areas `[N]` of triangle pairs `a, b` `[N, 3, 2]`.
pub fn intersection_area(a: &Tensor, b: &Tensor) -> Tensor {
    let (a, b) = (ccw(a), ccw(b));
    let n = a.size()[0];
    let count = Tensor::full([n], 3i64, (Kind::Int64, a.device()));
    clipped_area(&a, &count, &b, CAP)
}

/// Area `[N]` of the part of each counter-clockwise polygon `subject [N, M, 2]` (its
/// first `count [N]` vertices; the polygon may be non-convex) that lies inside the
/// convex counter-clockwise polygon `clip [N, K, 2]`: Sutherland–Hodgman against the
/// clip's `K` edges with at most `cap` vertices kept (a convex `M`-gon clipped by a
/// convex `K`-gon has at most `M + K`; a non-convex subject at most `2M + K`).
pub fn clipped_area(subject: &Tensor, count: &Tensor, clip: &Tensor, cap: i64) -> Tensor {
    let n = subject.size()[0];
    let m = subject.size()[1];
    let dev = subject.device();
    let kind = subject.kind();
    let mut poly = if m >= cap {
        subject.narrow(1, 0, cap)
    } else {
        Tensor::cat(&[subject.shallow_clone(), Tensor::zeros([n, cap - m, 2], (kind, dev))], 1)
    }; // [N, cap, 2]
    let mut count = count.clamp_max(cap);
    let idx = Tensor::arange(cap, (Kind::Int64, dev)).unsqueeze(0);
    let k = clip.size()[1];
    for e in 0..k {
        let ea = clip.select(1, e).unsqueeze(1);
        let eb = clip.select(1, (e + 1) % k).unsqueeze(1);
        let cnt = count.unsqueeze(1).clamp_min(1);
        let valid = idx.lt_tensor(&count.unsqueeze(1));
        let next = (&idx + 1).remainder_tensor(&cnt);
        let q = poly.gather(1, &next.unsqueeze(-1).expand([-1, cap, 2], false), false);
        let dp = cross2(&ea, &eb, &poly);
        let dq = cross2(&ea, &eb, &q);
        let inside_p = dp.ge(0.0);
        let inside_q = dq.ge(0.0);
        let den = &dp - &dq;
        let safe = den.where_self(&den.abs().gt(1e-12), &den.ones_like());
        let t = (&dp / safe).clamp(0.0, 1.0).unsqueeze(-1);
        let x = &poly + (&q - &poly) * t;
        let emit_p = inside_p.logical_and(&valid);
        let emit_x = inside_p.logical_xor(&inside_q).logical_and(&valid);
        // Candidates in order p_0, x_0, p_1, x_1, ...
        let cand = Tensor::stack(&[&poly, &x], 2).reshape([n, 2 * cap, 2]);
        let flag = Tensor::stack(&[emit_p, emit_x], 2).reshape([n, 2 * cap]);
        let order = flag.logical_not().to_kind(Kind::Int64).argsort_stable(true, 1, false);
        let picked = cand.gather(1, &order.unsqueeze(-1).expand([-1, 2 * cap, 2], false), false);
        poly = picked.narrow(1, 0, cap);
        count = flag.sum_dim_intlist(1, false, Kind::Int64).clamp_max(cap);
    }
    polygon_area(&poly, &count).clamp_min(0.0)
}

/// The two measures both exact forms are made of, `[N]` each: the summed areas
/// `|a| + |b|` and the intersection area `|a ∩ b|` of triangle pairs.
fn areas_and_intersection(a: &Tensor, b: &Tensor) -> (Tensor, Tensor) {
    (signed_area(a).abs() + signed_area(b).abs(), intersection_area(a, b))
}

/// Exact IoU `[N]` of triangle pairs.
pub fn triangle_iou(a: &Tensor, b: &Tensor) -> Tensor {
    let (sum, inter) = areas_and_intersection(a, b);
    let union = (sum - &inter).clamp_min(1e-12);
    inter / union
}

/// The pixel MSE `[N]` of sharp renders of triangle pairs on a window
/// `[−extent, extent]²`, at any resolution: the area of their symmetric difference over
/// the window's, `(|a| + |b| − 2 |a ∩ b|) / (2 extent)²` (the limit of
/// [`crate::raster::soft_mse`] as the grid refines and the blur vanishes, for
/// triangles inside the window).
pub fn exact_mse(a: &Tensor, b: &Tensor, extent: f64) -> Tensor {
    let (sum, inter) = areas_and_intersection(a, b);
    (sum - inter * 2.0).clamp_min(0.0) / (4.0 * extent * extent)
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec2;
    use hierrel_scene::geometry::{area, clip_by_convex, signed_area as sa};

    #[test]
    fn matches_polygon_clipping_on_random_pairs() {
        let mut state: u64 = 42;
        let mut rnd = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64 * 4.0 - 2.0
        };
        let n = 2000;
        let mut a = Vec::new();
        let mut b = Vec::new();
        for _ in 0..n {
            for _ in 0..6 {
                a.push(rnd());
            }
            for _ in 0..6 {
                b.push(rnd() * 0.8 + 0.2);
            }
        }
        let ta = Tensor::from_slice(&a).view([n as i64, 3, 2]);
        let tb = Tensor::from_slice(&b).view([n as i64, 3, 2]);
        let got: Vec<f64> = Vec::<f64>::try_from(intersection_area(&ta, &tb)).expect("values");
        let mut err: f64 = 0.0;
        for i in 0..n {
            let p = |v: &[f64], k: usize| DVec2::new(v[i * 6 + 2 * k], v[i * 6 + 2 * k + 1]);
            let mut pa = vec![p(&a, 0), p(&a, 1), p(&a, 2)];
            let mut pb = vec![p(&b, 0), p(&b, 1), p(&b, 2)];
            if sa(&pa) < 0.0 {
                pa.reverse();
            }
            if sa(&pb) < 0.0 {
                pb.reverse();
            }
            let want = area(&clip_by_convex(&pa, &pb));
            err = err.max((want - got[i]).abs());
        }
        assert!(err < 1e-9, "max error {err}");
        // Identical triangles: IoU 1; disjoint: 0.
        let iou: Vec<f64> = Vec::<f64>::try_from(triangle_iou(&ta, &ta)).expect("iou");
        let worst = iou.iter().map(|v| (v - 1.0).abs()).fold(0.0, f64::max);
        assert!(worst < 1e-9, "self-IoU off by {worst}");
        let far = &ta + 100.0;
        assert!(triangle_iou(&ta, &far).abs().max().double_value(&[]) == 0.0);
    }

    #[test]
    fn gradient_matches_finite_differences() {
        let gt = Tensor::from_slice(&[-0.6f64, -0.4, 0.5, -0.5, 0.1, 0.6]).view([1, 3, 2]);
        let base = [-0.5, -0.3, 0.6, -0.45, 0.0, 0.5];
        let p = Tensor::from_slice(&base).view([1, 3, 2]).set_requires_grad(true);
        let l = triangle_iou(&p, &gt).sum(Kind::Double);
        l.backward();
        let g: Vec<f64> = Vec::<f64>::try_from(p.grad().reshape([-1])).expect("grad");
        let h = 1e-6;
        for k in 0..6 {
            let f = |d: f64| {
                let mut v = base;
                v[k] += d;
                triangle_iou(&Tensor::from_slice(&v).view([1, 3, 2]), &gt).double_value(&[0])
            };
            let fd = (f(h) - f(-h)) / (2.0 * h);
            assert!((fd - g[k]).abs() < 1e-5, "coordinate {k}: {} vs {fd}", g[k]);
        }
    }

    #[test]
    fn exact_mse_is_the_limit_of_the_soft_renders() {
        // Overlapping, disjoint, identical and nested pairs inside a 1 m window.
        let a = Tensor::from_slice(&[
            -0.5f64, -0.4, 0.5, -0.5, 0.0, 0.6, //
            -0.9, -0.9, -0.4, -0.9, -0.9, -0.4, //
            0.1, 0.1, 0.8, 0.2, 0.3, 0.9, //
            -0.6, -0.6, 0.6, -0.6, 0.0, 0.7,
        ])
        .view([4, 3, 2]);
        let b = Tensor::from_slice(&[
            -0.3f64, -0.5, 0.6, -0.2, -0.1, 0.5, //
            0.4, 0.4, 0.9, 0.4, 0.4, 0.9, //
            0.1, 0.1, 0.8, 0.2, 0.3, 0.9, //
            -0.2, -0.3, 0.2, -0.3, 0.0, 0.1,
        ])
        .view([4, 3, 2]);
        let exact: Vec<f64> = Vec::<f64>::try_from(exact_mse(&a, &b, 1.0)).expect("mse");
        let soft: Vec<f64> = Vec::<f64>::try_from(crate::raster::soft_mse(&a, &b, 256, 1.0, 1e-7)).expect("mse");
        for (k, (e, s)) in exact.iter().zip(&soft).enumerate() {
            assert!((e - s).abs() < 4e-3, "pair {k}: exact {e} vs 256² render {s}");
        }
        assert!(exact[2].abs() < 1e-12, "identical triangles: {}", exact[2]);
        // Disjoint: both areas, over the 4 m² window.
        assert!((exact[1] - 0.25 / 4.0).abs() < 1e-12, "{}", exact[1]);
        // The gradient moves the prediction onto the ground truth where they overlap.
        let p = a.narrow(0, 0, 1).copy().set_requires_grad(true);
        exact_mse(&p, &b.narrow(0, 0, 1), 1.0).sum(Kind::Double).backward();
        let stepped = tch::no_grad(|| &p - p.grad() * 0.5);
        assert!(exact_mse(&stepped, &b.narrow(0, 0, 1), 1.0).double_value(&[0]) < exact[0]);
    }
}
