//! C2C triplets: the space between three non-overlapping boxes, tessellated by a
//! constrained Delaunay triangulation (spade).
//!
//! For three objects whose footprints do not overlap, the convex hull of their
//! twelve corners is the outer ring and the remaining corners, ordered by angle
//! about the three centroids' mean, the inner ring. The CDT's vertices are all
//! corners; its constraints are the box edges, the outer ring and the inner ring
//! (an inner-ring edge that would cross a box edge is left out, since a
//! constraint may not cross another). Kept: triangles whose centroid is outside
//! every box and outside the inner ring, whose corners belong to at least two
//! objects, and whose area is at least [`crate::MIN_AREA`].
//!
//! Which triples feed C2C: the region's O2O triangles whose three vertices are
//! distinct real objects (as in the paper's figure), with pairwise non-overlapping
//! footprints.

use crate::triplet::{triangle_area, Kind, Layout, Triplet, Vertex};
use crate::MIN_AREA;
use glam::DVec2;
use hierrel_scene::geometry::{box_intersection_area, convex_hull, point_in_polygon};
use hierrel_scene::OrientedBox;
use spade::{ConstrainedDelaunayTriangulation, Point2, Triangulation};

/// The C2C triplets of one object triple; `None` if two footprints overlap.
pub fn triple_c2c(objs: [u16; 3], boxes: &[OrientedBox], layout: &Layout, region: u16) -> Option<Vec<Triplet>> {
    let b = objs.map(|o| boxes[o as usize]);
    for (i, j) in [(0, 1), (0, 2), (1, 2)] {
        if box_intersection_area(&b[i], &b[j]) > 1e-9 {
            return None;
        }
    }
    // Corner id c = 4·slot + k, position from the layout (so tests can use any layout).
    let corners: Vec<DVec2> = (0..12).map(|c| layout.corners[objs[c / 4] as usize][c % 4]).collect();
    let mut cdt: ConstrainedDelaunayTriangulation<Point2<f64>> = ConstrainedDelaunayTriangulation::new();
    let mut handle_of = [usize::MAX; 12];
    let mut corner_of: Vec<usize> = Vec::new();
    for (c, p) in corners.iter().enumerate() {
        let Ok(h) = cdt.insert(Point2::new(p.x, p.y)) else { return Some(Vec::new()) };
        handle_of[c] = h.index();
        if h.index() >= corner_of.len() {
            corner_of.resize(h.index() + 1, usize::MAX);
        }
        if corner_of[h.index()] == usize::MAX {
            corner_of[h.index()] = c;
        }
    }
    let fixed = |c: usize| spade::handles::FixedVertexHandle::from_index(handle_of[c]);
    let add = |cdt: &mut ConstrainedDelaunayTriangulation<Point2<f64>>, a: usize, b: usize| {
        if handle_of[a] != handle_of[b] {
            cdt.try_add_constraint(fixed(a), fixed(b));
        }
    };
    for s in 0..3 {
        for k in 0..4 {
            add(&mut cdt, 4 * s + k, 4 * s + (k + 1) % 4);
        }
    }
    let hull = convex_hull(&corners);
    let hull_ids: Vec<usize> = hull.iter().filter_map(|h| corners.iter().position(|c| c == h)).collect();
    for w in 0..hull_ids.len() {
        add(&mut cdt, hull_ids[w], hull_ids[(w + 1) % hull_ids.len()]);
    }
    let centre = (b[0].center + b[1].center + b[2].center) / 3.0;
    let mut inner: Vec<usize> = (0..12).filter(|c| !hull.iter().any(|h| *h == corners[*c])).collect();
    inner.sort_by(|&x, &y| {
        let (dx, dy) = (corners[x] - centre, corners[y] - centre);
        dx.y.atan2(dx.x).total_cmp(&dy.y.atan2(dy.x))
    });
    let inner_ring: Vec<DVec2> = inner.iter().map(|&c| corners[c]).collect();
    if inner.len() >= 2 {
        for w in 0..inner.len() {
            add(&mut cdt, inner[w], inner[(w + 1) % inner.len()]);
        }
    }
    let mut out = Vec::new();
    for f in cdt.inner_faces() {
        let ids = f.vertices().map(|v| corner_of[v.fix().index()]);
        if ids.contains(&usize::MAX) {
            continue;
        }
        let slots = ids.map(|c| c / 4);
        if slots[0] == slots[1] && slots[1] == slots[2] {
            continue;
        }
        let tri = ids.map(|c| corners[c]);
        if triangle_area(&tri) < MIN_AREA {
            continue;
        }
        let c = (tri[0] + tri[1] + tri[2]) / 3.0;
        if b.iter().any(|bx| strictly_inside(bx, c)) {
            continue;
        }
        if inner_ring.len() >= 3 && point_in_polygon(c, &inner_ring) {
            continue;
        }
        out.push(Triplet { kind: Kind::C2C, region, v: ids.map(|c| Vertex::Corner(objs[c / 4], (c % 4) as u8)) });
    }
    Some(out)
}

fn strictly_inside(b: &OrientedBox, p: DVec2) -> bool {
    let l = b.to_local(p);
    l.x.abs() < b.half.x - 1e-9 && l.y.abs() < b.half.y - 1e-9
}
