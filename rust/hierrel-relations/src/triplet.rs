//! Triplets as references into a layout, so the losses can rebuild every triangle
//! from a denoised layout.

use glam::DVec2;
use hierrel_scene::{Scene, SceneObject};
use serde::{Deserialize, Serialize};

/// The three kinds of the paper's hierarchy.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Kind {
    /// Object to functional region: the region's dominant object and two adjacent
    /// corners of the region rectangle.
    O2R,
    /// Object to object: three object centroids (or two and a virtual node).
    O2O,
    /// Corner to corner: box corners of at least two objects.
    C2C,
}

/// One vertex of a triplet triangle, by reference.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Vertex {
    /// Ground-plane centroid of object `o`.
    Centroid(u16),
    /// Footprint corner `k` (0..4, counter-clockwise from local (−x, −z)) of object `o`.
    Corner(u16, u8),
    /// Corner `k` of region `r`'s rectangle: 0 (min x, min z), 1 (max x, min z),
    /// 2 (max x, max z), 3 (min x, max z).
    RegionCorner(u16, u8),
    /// Apex of the equilateral triangle on centroids `a`→`b`, on the left of the
    /// direction a→b when `left`, else on the right.
    Virtual {
        /// Object whose centroid starts the base segment.
        a: u16,
        /// Object whose centroid ends it.
        b: u16,
        /// `true`: the apex lies towards `(−d.z, d.x)` of the direction `d` = a→b (the
        /// left in the `(x, z)` plane drawn with z up); `false`: the other side.
        left: bool,
    },
    /// Where the segment between footprint corners `a` (object, corner) crosses the
    /// segment between corners `b` (in C2C: an inner-ring edge and a box edge, as a
    /// rule): rebuilt from any layout by [`crossing_point`], so it moves with the
    /// four corners.
    Crossing {
        /// The first segment's ends as (object, footprint corner); the point is held
        /// to this segment.
        a: [(u16, u8); 2],
        /// The second segment's ends as (object, footprint corner).
        b: [(u16, u8); 2],
    },
}

/// A functional region: DBSCAN cluster of objects.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Region {
    /// Object indices, ascending.
    pub members: Vec<u16>,
    /// The largest member (footprint area; ties: lowest index), the O2R apex.
    pub dominant: u16,
    /// Padding (x, z) added on each side of the centroids' min/max rectangle: zero,
    /// except along an axis where the members' centroids span under
    /// [`crate::DEGENERATE_EXTENT`]; there it is the dominant object's footprint
    /// half-extent (at least 0.1 m), so the rectangle never collapses.
    pub pad: [f32; 2],
}

/// One triangle of the hierarchy.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Triplet {
    /// Its level of the hierarchy.
    pub kind: Kind,
    /// The region it belongs to.
    pub region: u16,
    /// Its three vertices, by reference ([`Layout::triangle`] places them).
    pub v: [Vertex; 3],
}

/// Object ground-plane centroids and footprints of a layout, the input every
/// vertex resolves against.
#[derive(Debug, Clone)]
pub struct Layout {
    /// Ground-plane centroid `(x, z)` of each object, metres, in object order.
    pub centroids: Vec<DVec2>,
    /// Footprint corners of each object, metres, in
    /// [`OrientedBox::corners`](hierrel_scene::OrientedBox::corners) order
    /// (counter-clockwise from local (−x, −z)).
    pub corners: Vec<[DVec2; 4]>,
}

impl Layout {
    /// The layout of `objects` (entry `i` is object `i`'s footprint).
    pub fn from_objects(objects: &[SceneObject]) -> Self {
        Self {
            centroids: objects.iter().map(|o| o.footprint().center).collect(),
            corners: objects.iter().map(|o| o.footprint().corners()).collect(),
        }
    }

    /// The layout of a room's objects ([`Layout::from_objects`]).
    pub fn from_scene(scene: &Scene) -> Self {
        Self::from_objects(&scene.objects)
    }

    /// The rectangle `(min, max)` of a region in this layout.
    pub fn region_rect(&self, r: &Region) -> (DVec2, DVec2) {
        let (lo, hi) =
            hierrel_scene::geometry::bounds(&r.members.iter().map(|&m| self.centroids[m as usize]).collect::<Vec<_>>());
        let pad = DVec2::new(r.pad[0] as f64, r.pad[1] as f64);
        (lo - pad, hi + pad)
    }

    /// Position of a vertex in this layout.
    pub fn resolve(&self, v: Vertex, regions: &[Region]) -> DVec2 {
        match v {
            Vertex::Centroid(o) => self.centroids[o as usize],
            Vertex::Corner(o, k) => self.corners[o as usize][k as usize % 4],
            Vertex::RegionCorner(r, k) => {
                let (lo, hi) = self.region_rect(&regions[r as usize]);
                match k % 4 {
                    0 => lo,
                    1 => DVec2::new(hi.x, lo.y),
                    2 => hi,
                    _ => DVec2::new(lo.x, hi.y),
                }
            }
            Vertex::Virtual { a, b, left } => {
                virtual_apex(self.centroids[a as usize], self.centroids[b as usize], left)
            }
            Vertex::Crossing { a, b } => {
                let c = |(o, k): (u16, u8)| self.corners[o as usize][k as usize % 4];
                crossing_point(c(a[0]), c(a[1]), c(b[0]), c(b[1]))
            }
        }
    }

    /// The triangle of a triplet in this layout.
    pub fn triangle(&self, t: &Triplet, regions: &[Region]) -> [DVec2; 3] {
        t.v.map(|v| self.resolve(v, regions))
    }
}

/// Apex of the equilateral triangle on segment `a`→`b`.
pub fn virtual_apex(a: DVec2, b: DVec2, left: bool) -> DVec2 {
    let d = b - a;
    let perp = DVec2::new(-d.y, d.x) * if left { 1.0 } else { -1.0 };
    (a + b) * 0.5 + perp * (3f64.sqrt() * 0.5)
}

/// Smallest |cross product| (square metres) [`crossing_point`] divides by: two
/// segments closer to parallel than this are treated as if they were this far apart.
pub const CROSSING_MIN_DENOM: f64 = 1e-9;

/// The point where the line through `a`→`b` meets the line through `c`→`d`, held to
/// the segment `a`–`b` (`a + t (b − a)`, `t` clamped to `[0, 1]`). Exact for two
/// crossing segments; for a denoised layout where they no longer cross it stays on
/// `a`–`b` and finite (the denominator keeps its sign and at least
/// [`CROSSING_MIN_DENOM`]). The relationship losses build the same point on tensors.
pub fn crossing_point(a: DVec2, b: DVec2, c: DVec2, d: DVec2) -> DVec2 {
    let (r, s) = (b - a, d - c);
    let den = r.perp_dot(s);
    let den = if den >= 0.0 { den.max(CROSSING_MIN_DENOM) } else { den.min(-CROSSING_MIN_DENOM) };
    let t = ((c - a).perp_dot(s) / den).clamp(0.0, 1.0);
    a + r * t
}

/// Unsigned triangle area.
pub fn triangle_area(t: &[DVec2; 3]) -> f64 {
    hierrel_scene::geometry::cross(t[0], t[1], t[2]).abs() * 0.5
}

/// Largest interior angle, degrees (180 for a degenerate triangle).
pub fn max_angle_deg(t: &[DVec2; 3]) -> f64 {
    let mut best: f64 = 0.0;
    for i in 0..3 {
        let (p, q, r) = (t[i], t[(i + 1) % 3], t[(i + 2) % 3]);
        let (u, v) = (q - p, r - p);
        let (lu, lv) = (u.length(), v.length());
        if lu < 1e-12 || lv < 1e-12 {
            return 180.0;
        }
        best = best.max((u.dot(v) / (lu * lv)).clamp(-1.0, 1.0).acos().to_degrees());
    }
    best
}
