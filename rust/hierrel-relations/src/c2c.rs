//! C2C triplets: the space between three non-overlapping boxes, tessellated by a
//! constrained Delaunay triangulation (spade).
//!
//! For three objects whose footprints do not overlap, the convex hull of their
//! twelve corners is the outer ring and the remaining corners, ordered by angle
//! about the three centres' mean, the inner ring. Every box edge, every outer-ring
//! edge and every inner-ring edge is a constraint. Where an inner-ring edge crosses
//! a box edge (or, for a ring that winds round on itself, another inner-ring edge;
//! or two touching boxes' edges cross by rounding), the crossing point becomes a
//! vertex of its own, [`Vertex::Crossing`], rebuilt from the four corners of the two
//! segments, and both segments are split there, so no constraint crosses another
//! and the ground-truth and denoised triangles still correspond one to one.
//!
//! Kept: triangles whose centroid is outside every box and outside the inner-ring
//! polygon (even-odd), whose vertices touch at least two objects, and whose area is
//! at least [`crate::MIN_AREA`]. Together they cover the outer hull minus the boxes
//! minus the inner-ring polygon, which is the region the paper defines (tested on
//! random triples).
//!
//! Which triples feed C2C: the region's O2O triangles whose three vertices are
//! distinct real objects (as in the paper's figure), with pairwise non-overlapping
//! footprints.

use crate::triplet::{triangle_area, Kind, Layout, Triplet, Vertex};
use crate::MIN_AREA;
use glam::DVec2;
use hierrel_scene::geometry::{box_intersection_area, convex_hull, cross, point_in_polygon};
use hierrel_scene::OrientedBox;
use spade::handles::FixedVertexHandle;
use spade::{ConstrainedDelaunayTriangulation, Point2, Triangulation};

/// The C2C tessellation of one object triple.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TripleC2c {
    /// The C2C triangles kept (module docs), all of the triple's region.
    pub triplets: Vec<Triplet>,
    /// Crossing vertices inserted (segments split where they cross).
    pub crossings: usize,
    /// Constraints spade refused (they would cross another: only in numerically
    /// degenerate triples, where a crossing is too close to a corner to be found).
    pub refused_constraints: usize,
}

/// Positions enter the triangulation on a grid of this many steps per metre (1 µm),
/// as integers, so its orientation tests are exact: boxes that touch in the data
/// (a nightstand against a bed, both turned by 90°, off by float32 rounding) touch
/// exactly, and collinear edges are collinear.
const GRID_PER_M: f64 = 1e6;

/// Two segments whose directions differ by less than this sine are taken as running
/// along each other (they touch), not crossing: their crossing point would be
/// ill-conditioned.
const MIN_CROSSING_SINE: f64 = 1e-3;

/// The parameters `(t, u)` along `a`→`b` and `c`→`d` (grid points) where the two
/// segments cross properly (each strictly separates the other's ends, at an angle),
/// else `None`.
fn proper_crossing(a: DVec2, b: DVec2, c: DVec2, d: DVec2) -> Option<(f64, f64)> {
    let (o1, o2) = (cross(a, b, c), cross(a, b, d));
    let (o3, o4) = (cross(c, d, a), cross(c, d, b));
    let separated = |x: f64, y: f64| (x > 0.0 && y < 0.0) || (x < 0.0 && y > 0.0);
    if !(separated(o1, o2) && separated(o3, o4)) {
        return None;
    }
    let sine = (b - a).perp_dot(d - c).abs() / ((b - a).length() * (d - c).length()).max(f64::MIN_POSITIVE);
    (sine >= MIN_CROSSING_SINE).then(|| (o3 / (o3 - o4), o1 / (o1 - o2)))
}

/// The C2C triplets of one triple; `None` if two footprints overlap.
pub fn triple_c2c(objs: [u16; 3], boxes: &[OrientedBox], layout: &Layout, region: u16) -> Option<TripleC2c> {
    let b = objs.map(|o| boxes[o as usize]);
    for (i, j) in [(0, 1), (0, 2), (1, 2)] {
        if box_intersection_area(&b[i], &b[j]) > 1e-9 {
            return None;
        }
    }
    // Point ids 0..12 are the corners (id c = 4·slot + k, positions from the layout, so
    // tests can use any layout); crossing vertices follow. `grid` holds each point on
    // the 1 µm grid, where the tessellation is decided.
    let corner_ref = |c: usize| (objs[c / 4], (c % 4) as u8);
    let to_grid = |p: DVec2| (p * GRID_PER_M).round();
    let corners: Vec<DVec2> = (0..12).map(|c| to_grid(layout.corners[objs[c / 4] as usize][c % 4])).collect();
    let mut grid = corners.clone();
    let mut refs: Vec<Vertex> = (0..12).map(|c| Vertex::Corner(objs[c / 4], (c % 4) as u8)).collect();

    let hull = convex_hull(&corners);
    let hull_ids: Vec<usize> = hull.iter().filter_map(|h| corners.iter().position(|c| c == h)).collect();
    let centre = to_grid((b[0].center + b[1].center + b[2].center) / 3.0);
    let mut inner: Vec<usize> = (0..12).filter(|c| !hull.iter().any(|h| *h == corners[*c])).collect();
    inner.sort_by(|&x, &y| {
        let (dx, dy) = (corners[x] - centre, corners[y] - centre);
        dx.y.atan2(dx.x).total_cmp(&dy.y.atan2(dy.x))
    });
    let inner_ring: Vec<DVec2> = inner.iter().map(|&c| corners[c]).collect();
    let ring_edges: Vec<[usize; 2]> = match inner.len() {
        0 | 1 => Vec::new(),
        2 => vec![[inner[0], inner[1]]],
        n => (0..n).map(|w| [inner[w], inner[(w + 1) % n]]).collect(),
    };
    let box_edges = (0..12).map(|c| [c, 4 * (c / 4) + (c + 1) % 4]);
    let hull_edges = (0..hull_ids.len()).map(|w| [hull_ids[w], hull_ids[(w + 1) % hull_ids.len()]]);
    let segments: Vec<[usize; 2]> = box_edges.chain(hull_edges).chain(ring_edges.iter().copied()).collect();

    // Split points (parameter along the segment, point id) of every segment. Only
    // inner-ring edges cross box edges, or each other for a ring that winds round on
    // itself (an angular gap over 180° about the centre).
    let mut splits: Vec<Vec<(f64, usize)>> = vec![Vec::new(); segments.len()];
    let mut crossings = 0;
    for i in 0..segments.len() {
        for j in i + 1..segments.len() {
            let ([a, c], [p, q]) = (segments[i], segments[j]);
            if let Some((t, u)) = proper_crossing(corners[a], corners[c], corners[p], corners[q]) {
                grid.push((corners[a] + (corners[c] - corners[a]) * t).round());
                refs.push(Vertex::Crossing { a: [a, c].map(corner_ref), b: [p, q].map(corner_ref) });
                splits[i].push((t, grid.len() - 1));
                splits[j].push((u, grid.len() - 1));
                crossings += 1;
            }
        }
    }

    let mut cdt: ConstrainedDelaunayTriangulation<Point2<f64>> = ConstrainedDelaunayTriangulation::new();
    let mut handle_of = vec![usize::MAX; grid.len()];
    let mut point_of: Vec<usize> = Vec::new();
    for (id, p) in grid.iter().enumerate() {
        let Ok(h) = cdt.insert(Point2::new(p.x, p.y)) else { return Some(TripleC2c::default()) };
        handle_of[id] = h.index();
        if h.index() >= point_of.len() {
            point_of.resize(h.index() + 1, usize::MAX);
        }
        if point_of[h.index()] == usize::MAX {
            point_of[h.index()] = id;
        }
    }
    let mut refused = 0;
    for (ends, cuts) in segments.iter().zip(splits.iter_mut()) {
        cuts.sort_by(|x, y| x.0.total_cmp(&y.0));
        let seq: Vec<usize> =
            std::iter::once(ends[0]).chain(cuts.iter().map(|s| s.1)).chain(std::iter::once(ends[1])).collect();
        for w in seq.windows(2) {
            let (from, to) = (handle_of[w[0]], handle_of[w[1]]);
            if from != to
                && cdt
                    .try_add_constraint(FixedVertexHandle::from_index(from), FixedVertexHandle::from_index(to))
                    .is_empty()
            {
                refused += 1;
            }
        }
    }

    let touches = |v: Vertex| -> Vec<u16> {
        match v {
            Vertex::Corner(o, _) => vec![o],
            Vertex::Crossing { a, b } => vec![a[0].0, a[1].0, b[0].0, b[1].0],
            _ => Vec::new(),
        }
    };
    let mut out = Vec::new();
    for f in cdt.inner_faces() {
        let ids = f.vertices().map(|v| point_of[v.fix().index()]);
        if ids.contains(&usize::MAX) {
            continue;
        }
        let mut owners: Vec<u16> = ids.iter().flat_map(|&i| touches(refs[i])).collect();
        owners.sort_unstable();
        owners.dedup();
        if owners.len() < 2 {
            continue;
        }
        let v = ids.map(|i| refs[i]);
        if triangle_area(&v.map(|v| layout.resolve(v, &[]))) < MIN_AREA {
            continue;
        }
        let c = (grid[ids[0]] + grid[ids[1]] + grid[ids[2]]) / 3.0;
        if b.iter().any(|bx| strictly_inside(bx, c / GRID_PER_M)) {
            continue;
        }
        if inner_ring.len() >= 3 && point_in_polygon(c, &inner_ring) {
            continue;
        }
        out.push(Triplet { kind: Kind::C2C, region, v });
    }
    Some(TripleC2c { triplets: out, crossings, refused_constraints: refused })
}

fn strictly_inside(b: &OrientedBox, p: DVec2) -> bool {
    let l = b.to_local(p);
    l.x.abs() < b.half.x - 1e-9 && l.y.abs() < b.half.y - 1e-9
}
