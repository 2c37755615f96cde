//! Ground-plane geometry: oriented boxes, polygons, rotated-box IoU and GIoU.
//!
//! Coordinates are the ground plane `(x, z)` of the y-up scene frame, in metres,
//! stored in a [`DVec2`] as `(x, y) = (x, z)`. Angles follow ATISS: a yaw `θ` rotates
//! local `(x, z)` to world `(c·x + s·z, −s·x + c·z)`, so an object's front (local +z)
//! points along `(sin θ, cos θ)`. All computation is in `f64`.

use glam::DVec2;

/// Tolerance used to call an area or a cross product zero.
pub const EPS: f64 = 1e-12;

/// A rectangle on the ground plane: centre, half-extents along its local x and z
/// axes, and yaw about the up axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrientedBox {
    /// Centre on the ground plane, `(x, z)`, metres.
    pub center: DVec2,
    /// Half-extents along the box's local x and z axes, metres (the sides are twice
    /// these; zero gives a degenerate box of no area).
    pub half: DVec2,
    /// Yaw about the up (+y) axis, radians, ATISS convention (module docs): 0 puts the
    /// front (local +z) along world +z, π/2 along world +x. Not wrapped.
    pub yaw: f64,
}

impl OrientedBox {
    /// A box with centre `center` and half-extents `half` (metres) turned by `yaw`
    /// (radians); the values are stored as given, unchecked.
    pub fn new(center: DVec2, half: DVec2, yaw: f64) -> Self {
        Self { center, half, yaw }
    }

    /// World direction of the local x axis.
    pub fn axis_x(&self) -> DVec2 {
        let (s, c) = self.yaw.sin_cos();
        DVec2::new(c, -s)
    }

    /// World direction of the local z axis: the object's front.
    pub fn axis_z(&self) -> DVec2 {
        let (s, c) = self.yaw.sin_cos();
        DVec2::new(s, c)
    }

    /// Half the box's extent along the unit direction `u` (its projection radius).
    pub fn half_extent_along(&self, u: DVec2) -> f64 {
        self.half.x * self.axis_x().dot(u).abs() + self.half.y * self.axis_z().dot(u).abs()
    }

    /// Maps a point of the box's local frame to the ground plane.
    pub fn to_world(&self, local: DVec2) -> DVec2 {
        self.center + self.axis_x() * local.x + self.axis_z() * local.y
    }

    /// Maps a ground-plane point into the box's local frame.
    pub fn to_local(&self, world: DVec2) -> DVec2 {
        let d = world - self.center;
        DVec2::new(d.dot(self.axis_x()), d.dot(self.axis_z()))
    }

    /// The four corners, counter-clockwise in `(x, z)`: local (−,−), (+,−), (+,+), (−,+).
    pub fn corners(&self) -> [DVec2; 4] {
        let h = self.half;
        [
            self.to_world(DVec2::new(-h.x, -h.y)),
            self.to_world(DVec2::new(h.x, -h.y)),
            self.to_world(DVec2::new(h.x, h.y)),
            self.to_world(DVec2::new(-h.x, h.y)),
        ]
    }

    /// Area of the box, square metres (`4 · half.x · half.y`).
    pub fn area(&self) -> f64 {
        4.0 * self.half.x * self.half.y
    }

    /// True when `p` lies inside or on the box.
    pub fn contains(&self, p: DVec2) -> bool {
        let l = self.to_local(p);
        l.x.abs() <= self.half.x + 1e-9 && l.y.abs() <= self.half.y + 1e-9
    }

    /// Axis-aligned bounds `(min, max)` of the corners.
    pub fn aabb(&self) -> (DVec2, DVec2) {
        bounds(&self.corners())
    }
}

/// Wraps an angle to `(-π, π]`.
pub fn wrap_angle(a: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    let mut a = a % TAU;
    if a <= -PI {
        a += TAU;
    } else if a > PI {
        a -= TAU;
    }
    a
}

/// The multiple of 90° nearest `yaw` (wrapped to (−π, π]) when `yaw` is off it by more
/// than 1e-6 rad and at most `tol` rad: the square yaw a near-axis piece turns to
/// (the axis snap, the settle step's snaps); `None` for a piece already square or
/// turned further.
pub fn square_yaw_within(yaw: f64, tol: f64) -> Option<f64> {
    let q = std::f64::consts::FRAC_PI_2;
    let axis = wrap_angle((yaw / q).round() * q);
    let off = wrap_angle(yaw - axis).abs();
    (off > 1e-6 && off <= tol).then_some(axis)
}

/// Axis-aligned bounds `(min, max)` of a point set; `(+inf, -inf)` for an empty one.
pub fn bounds(points: &[DVec2]) -> (DVec2, DVec2) {
    points
        .iter()
        .fold((DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY)), |(lo, hi), p| (lo.min(*p), hi.max(*p)))
}

/// Twice the signed area of triangle `abc` (positive when counter-clockwise).
pub fn cross(a: DVec2, b: DVec2, c: DVec2) -> f64 {
    (b - a).perp_dot(c - a)
}

/// Signed polygon area by the shoelace formula (positive when counter-clockwise).
pub fn signed_area(poly: &[DVec2]) -> f64 {
    let n = poly.len();
    if n < 3 {
        return 0.0;
    }
    (0..n).map(|i| poly[i].perp_dot(poly[(i + 1) % n])).sum::<f64>() * 0.5
}

/// Unsigned polygon area.
pub fn area(poly: &[DVec2]) -> f64 {
    signed_area(poly).abs()
}

/// Convex hull, counter-clockwise, without collinear points (Andrew's monotone chain).
/// Fewer than three distinct non-collinear points give a hull of fewer than 3 points.
pub fn convex_hull(points: &[DVec2]) -> Vec<DVec2> {
    let mut pts: Vec<DVec2> = points.iter().copied().filter(|p| p.is_finite()).collect();
    pts.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    pts.dedup_by(|a, b| (*a - *b).length_squared() < 1e-24);
    if pts.len() < 3 {
        return pts;
    }
    let mut hull: Vec<DVec2> = Vec::with_capacity(pts.len() * 2);
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &DVec2>> =
            if pass == 0 { Box::new(pts.iter()) } else { Box::new(pts.iter().rev()) };
        for &p in iter {
            while hull.len() >= start + 2 && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= EPS {
                hull.pop();
            }
            hull.push(p);
        }
        hull.pop();
    }
    hull
}

/// Clips `subject` (any simple polygon) by the convex, counter-clockwise polygon
/// `clip` (Sutherland–Hodgman). The result's area is the area of the intersection.
pub fn clip_by_convex(subject: &[DVec2], clip: &[DVec2]) -> Vec<DVec2> {
    let mut out: Vec<DVec2> = subject.to_vec();
    let n = clip.len();
    for i in 0..n {
        if out.is_empty() {
            break;
        }
        let a = clip[i];
        let b = clip[(i + 1) % n];
        let input = std::mem::take(&mut out);
        let m = input.len();
        for j in 0..m {
            let p = input[j];
            let q = input[(j + 1) % m];
            let dp = cross(a, b, p);
            let dq = cross(a, b, q);
            if dp >= 0.0 {
                out.push(p);
            }
            if (dp >= 0.0) != (dq >= 0.0) {
                let t = dp / (dp - dq);
                out.push(p + (q - p) * t);
            }
        }
    }
    out
}

/// Area of the intersection of two convex counter-clockwise polygons.
pub fn convex_intersection_area(a: &[DVec2], b: &[DVec2]) -> f64 {
    area(&clip_by_convex(a, b))
}

/// Intersection area of two oriented boxes.
pub fn box_intersection_area(a: &OrientedBox, b: &OrientedBox) -> f64 {
    // Cheap rejection on bounding circles before clipping.
    let r = a.half.length() + b.half.length();
    if (a.center - b.center).length_squared() > r * r {
        return 0.0;
    }
    convex_intersection_area(&a.corners(), &b.corners())
}

/// The signed clearance between two oriented boxes on the ground plane, metres: over
/// the four box axes (separating-axis test), the widest gap between their
/// projections. Positive: the boxes are apart, and for boxes facing each other (a
/// nightstand beside a bed) it is the gap between the facing sides; negative: they
/// interpenetrate, and its magnitude is [`penetration_depth`].
pub fn signed_gap(a: &OrientedBox, b: &OrientedBox) -> f64 {
    let (ca, cb) = (a.corners(), b.corners());
    let mut gap = f64::NEG_INFINITY;
    for axis in [a.axis_x(), a.axis_z(), b.axis_x(), b.axis_z()] {
        let span = |c: &[DVec2; 4]| {
            c.iter().map(|p| p.dot(axis)).fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)))
        };
        let ((a0, a1), (b0, b1)) = (span(&ca), span(&cb));
        // The gap along this axis; negative, the shorter of the two moves that part
        // the projections (a contained box must leave by its own width too).
        gap = gap.max((b0 - a1).max(a0 - b1));
    }
    gap
}

/// How deep two oriented boxes interpenetrate on the ground plane: over the four box
/// axes, the shortest move along one that parts their projections — the parting
/// move, metres; 0 when they are apart (`max(0, −signed_gap)`).
pub fn penetration_depth(a: &OrientedBox, b: &OrientedBox) -> f64 {
    (-signed_gap(a, b)).max(0.0)
}

/// Rotated-box IoU on the ground plane, in `[0, 1]`; 0 when both boxes are empty.
pub fn iou(a: &OrientedBox, b: &OrientedBox) -> f64 {
    let inter = box_intersection_area(a, b);
    let union = a.area() + b.area() - inter;
    if union <= EPS {
        0.0
    } else {
        (inter / union).clamp(0.0, 1.0)
    }
}

/// Generalised IoU (Rezatofighi et al.) of two rotated boxes, in `[-1, 1]`:
/// `IoU − |C \ (A ∪ B)| / |C|`, with `C` the convex hull of both boxes' corners
/// (the smallest convex set enclosing both; for axis-aligned boxes the enclosing
/// rectangle would be used instead and give slightly lower values).
pub fn giou(a: &OrientedBox, b: &OrientedBox) -> f64 {
    let inter = box_intersection_area(a, b);
    let union = a.area() + b.area() - inter;
    let mut pts = a.corners().to_vec();
    pts.extend_from_slice(&b.corners());
    let hull_area = area(&convex_hull(&pts));
    if hull_area <= EPS || union <= EPS {
        return 0.0;
    }
    let iou = inter / union;
    (iou - (hull_area - union) / hull_area).clamp(-1.0, 1.0)
}

/// Even-odd point-in-polygon test (points on the boundary may go either way).
pub fn point_in_polygon(p: DVec2, poly: &[DVec2]) -> bool {
    let n = poly.len();
    let mut inside = false;
    let mut j = n.wrapping_sub(1);
    for i in 0..n {
        let (a, b) = (poly[i], poly[j]);
        if (a.y > p.y) != (b.y > p.y) {
            let x = a.x + (p.y - a.y) * (b.x - a.x) / (b.y - a.y);
            if p.x < x {
                inside = !inside;
            }
        }
        j = i;
    }
    inside
}

/// Distance from `p` to segment `ab`.
pub fn point_segment_distance(p: DVec2, a: DVec2, b: DVec2) -> f64 {
    let ab = b - a;
    let len2 = ab.length_squared();
    let t = if len2 <= EPS { 0.0 } else { ((p - a).dot(ab) / len2).clamp(0.0, 1.0) };
    (a + ab * t - p).length()
}

/// Triangulates a simple polygon by ear clipping; returns index triples into `poly`,
/// each triangle counter-clockwise. Degenerate input (fewer than three vertices or
/// zero area) gives no triangles.
pub fn triangulate_polygon(poly: &[DVec2]) -> Vec<[usize; 3]> {
    let n = poly.len();
    if n < 3 || area(poly) <= EPS {
        return Vec::new();
    }
    let mut idx: Vec<usize> = (0..n).collect();
    if signed_area(poly) < 0.0 {
        idx.reverse();
    }
    let mut tris = Vec::with_capacity(n - 2);
    let mut guard = 0;
    while idx.len() > 3 && guard < n * n {
        guard += 1;
        let m = idx.len();
        let mut clipped = false;
        for k in 0..m {
            let (ia, ib, ic) = (idx[(k + m - 1) % m], idx[k], idx[(k + 1) % m]);
            let (a, b, c) = (poly[ia], poly[ib], poly[ic]);
            if cross(a, b, c) <= EPS {
                continue;
            }
            let blocked = idx.iter().any(|&j| {
                j != ia
                    && j != ib
                    && j != ic
                    && cross(a, b, poly[j]) >= -EPS
                    && cross(b, c, poly[j]) >= -EPS
                    && cross(c, a, poly[j]) >= -EPS
            });
            if !blocked {
                tris.push([ia, ib, ic]);
                idx.remove(k);
                clipped = true;
                break;
            }
        }
        if !clipped {
            // Only collinear runs remain: drop a flat vertex and go on.
            idx.remove(0);
        }
    }
    if idx.len() == 3 && cross(poly[idx[0]], poly[idx[1]], poly[idx[2]]) > EPS {
        tris.push([idx[0], idx[1], idx[2]]);
    }
    tris
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};

    fn b(x: f64, z: f64, hx: f64, hz: f64, yaw: f64) -> OrientedBox {
        OrientedBox::new(DVec2::new(x, z), DVec2::new(hx, hz), yaw)
    }

    #[test]
    fn front_follows_atiss_convention() {
        let bx = b(0.0, 0.0, 1.0, 0.5, FRAC_PI_2);
        assert!((bx.axis_z() - DVec2::new(1.0, 0.0)).length() < 1e-12);
        assert!(signed_area(&bx.corners()) > 0.0);
        assert!((area(&bx.corners()) - 2.0).abs() < 1e-12);
    }

    #[test]
    fn iou_known_answers() {
        let a = b(0.0, 0.0, 1.0, 1.0, 0.0);
        assert!((iou(&a, &a) - 1.0).abs() < 1e-12);
        let shifted = b(1.0, 0.0, 1.0, 1.0, 0.0);
        assert!((iou(&a, &shifted) - 2.0 / 6.0).abs() < 1e-12);
        // A square rotated 45° inside a larger one: the overlap is the small square.
        let diamond = b(0.0, 0.0, 0.5, 0.5, FRAC_PI_4);
        assert!((iou(&a, &diamond) - 1.0 / 4.0).abs() < 1e-12);
        // Yaw by π is the same footprint.
        assert!((iou(&a, &b(0.0, 0.0, 1.0, 1.0, PI)) - 1.0).abs() < 1e-9);
        assert_eq!(iou(&a, &b(5.0, 0.0, 1.0, 1.0, 0.3)), 0.0);
    }

    #[test]
    fn penetration_depth_is_the_shortest_parting_move() {
        let a = b(0.0, 0.0, 1.0, 1.0, 0.0); // half-extents 1: x in [-1, 1]
                                            // Overlapping by 0.3 along x (and 2 along z): 0.3.
        assert!((penetration_depth(&a, &b(1.7, 0.0, 1.0, 1.0, 0.0)) - 0.3).abs() < 1e-12);
        assert!((penetration_depth(&a, &b(0.0, -1.9, 1.0, 1.0, FRAC_PI_2)) - 0.1).abs() < 1e-12);
        assert_eq!(penetration_depth(&a, &b(2.5, 0.0, 1.0, 1.0, 0.0)), 0.0);
        // A box inside another must move out by its own width plus the rest.
        assert!((penetration_depth(&a, &b(0.0, 0.0, 0.2, 0.2, 0.0)) - 1.2).abs() < 1e-12);
        // A corner of a diamond poking 0.1 into the square: its apex at x = 0.9.
        let s = 0.5f64.sqrt();
        let diamond = b(0.9 + s, 0.0, 0.5, 0.5, FRAC_PI_4);
        assert!((penetration_depth(&a, &diamond) - 0.1).abs() < 1e-9);
    }

    #[test]
    fn signed_gap_is_the_facing_clearance_or_minus_the_depth() {
        let a = b(0.0, 0.0, 1.0, 1.0, 0.0);
        // A nightstand 0.05 m beside the side at x = 1, turned a quarter: still 0.05.
        assert!((signed_gap(&a, &b(1.25, 0.3, 0.2, 0.5, 0.0)) - 0.05).abs() < 1e-12);
        assert!((signed_gap(&a, &b(1.25, 0.3, 0.5, 0.2, FRAC_PI_2)) - 0.05).abs() < 1e-12);
        // Apart diagonally: the wider of the two axis gaps (0.5 along x, 0.2 along z).
        assert!((signed_gap(&a, &b(2.5, 2.2, 1.0, 1.0, 0.0)) - 0.5).abs() < 1e-12);
        // Touching: 0; overlapping: minus the parting move, as penetration_depth.
        assert!(signed_gap(&a, &b(2.0, 0.0, 1.0, 1.0, 0.0)).abs() < 1e-12);
        for other in [b(1.7, 0.0, 1.0, 1.0, 0.0), b(0.0, 0.0, 0.2, 0.2, 0.0), b(0.3, 0.1, 0.4, 1.5, 0.4)] {
            assert!((signed_gap(&a, &other) + penetration_depth(&a, &other)).abs() < 1e-12);
            assert!((signed_gap(&a, &other) - signed_gap(&other, &a)).abs() < 1e-12, "symmetric");
        }
    }

    #[test]
    fn giou_known_answers() {
        let a = b(0.0, 0.0, 1.0, 1.0, 0.0);
        assert!((giou(&a, &a) - 1.0).abs() < 1e-12);
        // Two unit squares 2 m apart on x: hull 2 x 6 = 12... here hull is [−1,5]x[−1,1].
        let far = b(4.0, 0.0, 1.0, 1.0, 0.0);
        let g = giou(&a, &far);
        assert!((g - (0.0 - (12.0 - 8.0) / 12.0)).abs() < 1e-12, "{g}");
        assert!(giou(&a, &b(100.0, 0.0, 1.0, 1.0, 0.0)) < -0.9);
    }

    #[test]
    fn hull_and_point_in_polygon() {
        let pts = [
            DVec2::new(0.0, 0.0),
            DVec2::new(1.0, 0.0),
            DVec2::new(1.0, 1.0),
            DVec2::new(0.0, 1.0),
            DVec2::new(0.5, 0.5),
            DVec2::new(0.5, 0.0),
        ];
        let h = convex_hull(&pts);
        assert_eq!(h.len(), 4);
        assert!((signed_area(&h) - 1.0).abs() < 1e-12);
        let l = [
            DVec2::new(0.0, 0.0),
            DVec2::new(2.0, 0.0),
            DVec2::new(2.0, 1.0),
            DVec2::new(1.0, 1.0),
            DVec2::new(1.0, 2.0),
            DVec2::new(0.0, 2.0),
        ];
        assert!(point_in_polygon(DVec2::new(0.5, 1.5), &l));
        assert!(!point_in_polygon(DVec2::new(1.5, 1.5), &l));
        let tris = triangulate_polygon(&l);
        assert_eq!(tris.len(), 4);
        let tri_area: f64 = tris.iter().map(|t| area(&[l[t[0]], l[t[1]], l[t[2]]])).sum();
        assert!((tri_area - 3.0).abs() < 1e-12);
        // Clipping a concave subject by a convex box gives the exact overlap.
        let clip = b(1.5, 1.5, 0.5, 0.5, 0.0).corners();
        assert!(area(&clip_by_convex(&l, &clip)) < 1e-12);
        let clip = b(1.0, 1.0, 0.5, 0.5, 0.0).corners();
        assert!((area(&clip_by_convex(&l, &clip)) - 0.75).abs() < 1e-12);
    }

    #[test]
    fn degenerate_inputs_do_not_panic() {
        let z = b(0.0, 0.0, 0.0, 0.0, 0.0);
        assert_eq!(iou(&z, &z), 0.0);
        assert_eq!(giou(&z, &z), 0.0);
        assert!(convex_hull(&[DVec2::ZERO; 5]).len() < 3);
        assert!(triangulate_polygon(&[DVec2::ZERO, DVec2::X, DVec2::X * 2.0]).is_empty());
        assert!(convex_hull(&[DVec2::new(f64::NAN, 0.0)]).is_empty());
    }
}
