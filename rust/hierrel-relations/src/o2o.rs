//! O2O triplets inside a region, with every variant of the paper's ablation:
//! two nearest neighbours, Delaunay (spade), weighted Delaunay (a regular
//! triangulation, built here as the lower hull of the lifted points), and weighted
//! Delaunay with point links (the paper's default).
//!
//! Degenerate cases, handled the same way for every variant:
//! * objects whose centroids coincide (within 2 mm; a lamp hung above a table)
//!   are triangulated once, and each twin gets copies of its representative's
//!   triangles; a region whose centroids all coincide links every member to the
//!   dominant object's back edge (its corners 0 and 1);
//! * two distinct centroids get a virtual node: the equilateral triangle on them;
//! * collinear centroids get a chain of virtual equilateral triangles on
//!   consecutive pairs along the line;
//! * triangles under [`crate::MIN_AREA`] are dropped.

use crate::triplet::{triangle_area, Kind, Layout, Region, Triplet, Vertex};
use crate::{O2oMethod, MIN_AREA};
use glam::DVec2;
use hierrel_scene::geometry::cross;
use serde::{Deserialize, Serialize};
use spade::{DelaunayTriangulation, Point2, Triangulation};
use std::collections::BTreeSet;

/// Centroids closer than this (metres) count as one point.
pub const COINCIDENT: f64 = 2e-3;

/// Per-region bookkeeping of the O2O construction.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct O2oCounters {
    /// Objects that the weighted triangulation left without a triangle.
    pub unconnected_wdt: usize,
    /// Of those, objects linked by the point-link step.
    pub point_linked: usize,
    /// Objects still without an O2O triangle in the output.
    pub uncovered: usize,
    /// Regions handled with virtual nodes (two distinct centroids, or collinear).
    pub virtual_regions: usize,
    /// Objects sharing a centroid with another member.
    pub coincident: usize,
    /// Triangles dropped as degenerate.
    pub degenerate_dropped: usize,
}

/// Delaunay triangles of 2-D points (index triples, counter-clockwise).
pub fn delaunay(points: &[DVec2]) -> Vec<[usize; 3]> {
    let mut dt: DelaunayTriangulation<Point2<f64>> = DelaunayTriangulation::new();
    let mut handle_to_index = Vec::new();
    for (i, p) in points.iter().enumerate() {
        if let Ok(h) = dt.insert(Point2::new(p.x, p.y)) {
            if h.index() >= handle_to_index.len() {
                handle_to_index.resize(h.index() + 1, usize::MAX);
            }
            if handle_to_index[h.index()] == usize::MAX {
                handle_to_index[h.index()] = i;
            }
        }
    }
    dt.inner_faces()
        .map(|f| f.vertices().map(|v| handle_to_index[v.fix().index()]))
        .filter(|t| t.iter().all(|i| *i != usize::MAX))
        .collect()
}

/// Weighted Delaunay (regular) triangulation: the lower convex hull of the points
/// lifted to `z = x² + y² − w`, projected back. Points lifted above the hull are
/// redundant and appear in no triangle. Coplanar lifted points (co-circular with
/// equal weights) form one facet, triangulated as a fan of its convex hull. Exact
/// orientation tests (`robust::orient3d`); O(n⁴), fine for n ≤ 21.
pub fn weighted_delaunay(points: &[DVec2], weights: &[f64]) -> Vec<[usize; 3]> {
    let n = points.len();
    let lift =
        |i: usize| robust::Coord3D { x: points[i].x, y: points[i].y, z: points[i].length_squared() - weights[i] };
    let mut facets: BTreeSet<Vec<usize>> = BTreeSet::new();
    for i in 0..n {
        for j in i + 1..n {
            for k in j + 1..n {
                let (a, b, c) = (points[i], points[j], points[k]);
                let o = cross(a, b, c);
                if o.abs() <= 1e-14 {
                    continue;
                }
                let (j2, k2) = if o > 0.0 { (j, k) } else { (k, j) };
                let (pa, pb, pc) = (lift(i), lift(j2), lift(k2));
                let mut on = vec![i, j, k];
                let mut lower = true;
                for l in 0..n {
                    if l == i || l == j || l == k {
                        continue;
                    }
                    let s = robust::orient3d(pa, pb, pc, lift(l));
                    if s > 0.0 {
                        lower = false;
                        break;
                    }
                    if s == 0.0 {
                        on.push(l);
                    }
                }
                if lower {
                    on.sort_unstable();
                    facets.insert(on);
                }
            }
        }
    }
    let mut out = Vec::new();
    for f in facets {
        if f.len() == 3 {
            let (a, b, c) = (f[0], f[1], f[2]);
            out.push(if cross(points[a], points[b], points[c]) > 0.0 { [a, b, c] } else { [a, c, b] });
            continue;
        }
        // A coplanar facet: fan over the convex hull of its points.
        let pts: Vec<DVec2> = f.iter().map(|&i| points[i]).collect();
        let hull = hierrel_scene::geometry::convex_hull(&pts);
        let ids: Vec<usize> = hull.iter().filter_map(|h| f.iter().copied().find(|&i| points[i] == *h)).collect();
        for w in 1..ids.len().saturating_sub(1) {
            out.push([ids[0], ids[w], ids[w + 1]]);
        }
    }
    // Facets found from several triples are identical sets; a point lying exactly
    // on a coplanar facet's hull edge can make two facets overlap: keep the first
    // triangle over any given area by rejecting triangles whose centroid lies inside
    // one already kept.
    let mut kept: Vec<[usize; 3]> = Vec::with_capacity(out.len());
    for t in out {
        let c = (points[t[0]] + points[t[1]] + points[t[2]]) / 3.0;
        let inside = kept.iter().any(|k| {
            let (a, b, d) = (points[k[0]], points[k[1]], points[k[2]]);
            cross(a, b, c) > 1e-12 && cross(b, d, c) > 1e-12 && cross(d, a, c) > 1e-12
        });
        if !inside {
            kept.push(t);
        }
    }
    kept
}

/// Two nearest neighbours: each point with its two nearest points.
pub fn two_nearest(points: &[DVec2]) -> Vec<[usize; 3]> {
    let n = points.len();
    let mut set = BTreeSet::new();
    for i in 0..n {
        let mut others: Vec<usize> = (0..n).filter(|&j| j != i).collect();
        others.sort_by(|&a, &b| {
            (points[a] - points[i])
                .length_squared()
                .total_cmp(&(points[b] - points[i]).length_squared())
                .then(a.cmp(&b))
        });
        if others.len() >= 2 {
            let mut t = [i, others[0], others[1]];
            t.sort_unstable();
            set.insert(t);
        }
    }
    set.into_iter().collect()
}

fn contains(t: &[DVec2; 3], p: DVec2) -> bool {
    let s = cross(t[0], t[1], t[2]).signum();
    (0..3).all(|i| cross(t[i], t[(i + 1) % 3], p) * s >= -1e-12)
}

/// Point links: every point missing from the weighted triangulation is linked by a
/// Delaunay triangulation inside the triangle that contains it, which replaces that
/// triangle. Points in no triangle (on the hull's edge) are joined to the nearest
/// edge. Returns the new triangles and how many points were linked.
pub fn point_links(points: &[DVec2], tris: Vec<[usize; 3]>) -> (Vec<[usize; 3]>, usize) {
    let used: BTreeSet<usize> = tris.iter().flatten().copied().collect();
    let missing: Vec<usize> = (0..points.len()).filter(|i| !used.contains(i)).collect();
    if missing.is_empty() {
        return (tris, 0);
    }
    if tris.is_empty() {
        return (delaunay(points), missing.len());
    }
    let mut inside: Vec<Vec<usize>> = vec![Vec::new(); tris.len()];
    let mut stray = Vec::new();
    for &m in &missing {
        let tri_pts = |t: &[usize; 3]| [points[t[0]], points[t[1]], points[t[2]]];
        match tris.iter().position(|t| contains(&tri_pts(t), points[m])) {
            Some(k) => inside[k].push(m),
            None => stray.push(m),
        }
    }
    let mut out = Vec::new();
    let mut linked = 0;
    for (t, extra) in tris.iter().zip(inside) {
        if extra.is_empty() {
            out.push(*t);
            continue;
        }
        let ids: Vec<usize> = t.iter().copied().chain(extra.iter().copied()).collect();
        let local: Vec<DVec2> = ids.iter().map(|&i| points[i]).collect();
        let sub = delaunay(&local);
        linked += extra.iter().filter(|e| sub.iter().flatten().any(|&l| ids[l] == **e)).count();
        out.extend(sub.into_iter().map(|s| s.map(|l| ids[l])));
    }
    for m in stray {
        if let Some(t) = nearest_edge_triangle(points, &out, m) {
            out.push(t);
            linked += 1;
        }
    }
    (out, linked)
}

/// The triangle joining `p` to the nearest edge of `tris` that makes a
/// non-degenerate triangle.
fn nearest_edge_triangle(points: &[DVec2], tris: &[[usize; 3]], p: usize) -> Option<[usize; 3]> {
    let mut best: Option<(f64, [usize; 3])> = None;
    for t in tris {
        for e in 0..3 {
            let (a, b) = (t[e], t[(e + 1) % 3]);
            let tri = [points[p], points[a], points[b]];
            if triangle_area(&tri) < MIN_AREA {
                continue;
            }
            let d = hierrel_scene::geometry::point_segment_distance(points[p], points[a], points[b]);
            if best.is_none_or(|(bd, _)| d < bd) {
                best = Some((d, [p, a, b]));
            }
        }
    }
    best.map(|b| b.1)
}

/// Builds the O2O triplets of one region with index `region_index`.
pub fn region_o2o(
    region: &Region,
    region_index: u16,
    layout: &Layout,
    weights: &[f64],
    method: O2oMethod,
    counters: &mut O2oCounters,
) -> Vec<Triplet> {
    let members = &region.members;
    let mk = |v: [Vertex; 3]| Triplet { kind: Kind::O2O, region: region_index, v };
    if members.len() < 2 {
        return Vec::new();
    }
    // Representatives of coincident centroids.
    let mut reps: Vec<u16> = Vec::new();
    let mut twins: Vec<(u16, u16)> = Vec::new();
    for &m in members {
        let p = layout.centroids[m as usize];
        match reps.iter().find(|&&r| (layout.centroids[r as usize] - p).length() < COINCIDENT) {
            Some(&r) => twins.push((m, r)),
            None => reps.push(m),
        }
    }
    counters.coincident += twins.len();
    let mut out: Vec<Triplet> = Vec::new();
    if reps.len() == 1 {
        // All centroids coincide: link each member to the dominant's back edge.
        let d = region.dominant;
        for &m in members.iter().filter(|&&m| m != d) {
            out.push(mk([Vertex::Centroid(m), Vertex::Corner(d, 0), Vertex::Corner(d, 1)]));
        }
        return finish(out, layout, counters);
    }
    let pts: Vec<DVec2> = reps.iter().map(|&r| layout.centroids[r as usize]).collect();
    if pts.len() == 2 || is_line(&pts) {
        counters.virtual_regions += 1;
        let dir = (pts[1] - pts[0]).normalize_or_zero();
        let mut order: Vec<usize> = (0..pts.len()).collect();
        order.sort_by(|&a, &b| pts[a].dot(dir).total_cmp(&pts[b].dot(dir)));
        for w in order.windows(2) {
            let (a, b) = (reps[w[0]], reps[w[1]]);
            out.push(mk([Vertex::Centroid(a), Vertex::Centroid(b), Vertex::Virtual { a, b, left: true }]));
        }
    } else {
        let rep_w: Vec<f64> = reps.iter().map(|&r| weights[r as usize]).collect();
        let tris = match method {
            O2oMethod::TwoNearest => two_nearest(&pts),
            O2oMethod::Delaunay => delaunay(&pts),
            O2oMethod::WeightedDelaunay | O2oMethod::PointLinks => {
                let w = weighted_delaunay(&pts, &rep_w);
                let used: BTreeSet<usize> = w.iter().flatten().copied().collect();
                counters.unconnected_wdt += pts.len() - used.len();
                if method == O2oMethod::PointLinks {
                    let (t, linked) = point_links(&pts, w);
                    counters.point_linked += linked;
                    t
                } else {
                    w
                }
            }
        };
        out.extend(tris.into_iter().map(|t| mk(t.map(|i| Vertex::Centroid(reps[i])))));
    }
    let mut out = finish(out, layout, counters);
    if method != O2oMethod::WeightedDelaunay {
        // Coverage: a representative left without a triangle (its only triangles were
        // slivers) is tied to its nearest representative by a virtual node.
        let covered: BTreeSet<u16> = out.iter().flat_map(|t| t.v).filter_map(centroid_of).collect();
        for (k, &r) in reps.iter().enumerate() {
            if covered.contains(&r) {
                continue;
            }
            let near = (0..reps.len())
                .filter(|&j| j != k)
                .min_by(|&a, &b| (pts[a] - pts[k]).length_squared().total_cmp(&(pts[b] - pts[k]).length_squared()));
            if let Some(j) = near {
                let b = reps[j];
                out.push(mk([Vertex::Centroid(r), Vertex::Centroid(b), Vertex::Virtual { a: r, b, left: true }]));
            }
        }
    }
    // Twins take copies of their representative's triangles.
    let base = out.clone();
    for (twin, rep) in twins {
        for t in &base {
            if t.v.contains(&Vertex::Centroid(rep)) {
                let v = t.v.map(|x| match x {
                    Vertex::Centroid(o) if o == rep => Vertex::Centroid(twin),
                    Vertex::Virtual { a, b, left } if a == rep => Vertex::Virtual { a: twin, b, left },
                    Vertex::Virtual { a, b, left } if b == rep => Vertex::Virtual { a, b: twin, left },
                    other => other,
                });
                out.push(mk(v));
            }
        }
    }
    let out = finish(out, layout, counters);
    let covered: BTreeSet<u16> = out.iter().flat_map(|t| t.v).filter_map(object_of).collect();
    counters.uncovered += members.iter().filter(|m| !covered.contains(m)).count();
    out
}

/// The object a vertex belongs to (centroid or box corner).
fn object_of(v: Vertex) -> Option<u16> {
    match v {
        Vertex::Centroid(o) | Vertex::Corner(o, _) => Some(o),
        _ => None,
    }
}

fn centroid_of(v: Vertex) -> Option<u16> {
    match v {
        Vertex::Centroid(o) => Some(o),
        _ => None,
    }
}

/// True when all points lie on one line (relative tolerance 1e-6).
fn is_line(pts: &[DVec2]) -> bool {
    let (lo, hi) = hierrel_scene::geometry::bounds(pts);
    let scale = (hi - lo).length().max(1e-9);
    let a = pts[0];
    let far =
        pts.iter().copied().max_by(|p, q| (*p - a).length_squared().total_cmp(&(*q - a).length_squared())).unwrap_or(a);
    let d = (far - a).normalize_or_zero();
    pts.iter().all(|p| (*p - a).perp_dot(d).abs() <= 1e-6 * scale)
}

/// Drops degenerate triangles and duplicates.
fn finish(tris: Vec<Triplet>, layout: &Layout, counters: &mut O2oCounters) -> Vec<Triplet> {
    let mut seen = BTreeSet::new();
    let mut out = Vec::with_capacity(tris.len());
    for t in tris {
        let mut key = t.v;
        key.sort();
        if !seen.insert(key) {
            continue;
        }
        if triangle_area(&layout.triangle(&t, &[])) < MIN_AREA {
            counters.degenerate_dropped += 1;
            continue;
        }
        out.push(t);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(x: f64, y: f64) -> DVec2 {
        DVec2::new(x, y)
    }

    #[test]
    fn equal_weights_give_delaunay() {
        let pts = [p(0.0, 0.0), p(2.0, 0.1), p(1.1, 1.7), p(3.0, 1.9), p(-0.5, 2.2)];
        let mut a: Vec<[usize; 3]> = delaunay(&pts)
            .into_iter()
            .map(|mut t| {
                t.sort_unstable();
                t
            })
            .collect();
        let mut b: Vec<[usize; 3]> = weighted_delaunay(&pts, &[0.3; 5])
            .into_iter()
            .map(|mut t| {
                t.sort_unstable();
                t
            })
            .collect();
        a.sort();
        b.sort();
        assert_eq!(a, b);
    }

    #[test]
    fn square_of_four_is_two_triangles() {
        let pts = [p(-1.0, -1.0), p(1.0, -1.0), p(1.0, 1.0), p(-1.0, 1.0)];
        let w = weighted_delaunay(&pts, &[0.5; 4]);
        assert_eq!(w.len(), 2);
        let area: f64 = w.iter().map(|t| triangle_area(&[pts[t[0]], pts[t[1]], pts[t[2]]])).sum();
        assert!((area - 4.0).abs() < 1e-12);
    }

    #[test]
    fn heavy_point_hides_a_light_one_and_point_links_recover_it() {
        // A light point near a very heavy one is redundant in the regular triangulation.
        let pts = [p(0.0, 0.0), p(4.0, 0.0), p(2.0, 3.0), p(2.0, 1.0)];
        let weights = [6.0, 6.0, 6.0, 0.0];
        let w = weighted_delaunay(&pts, &weights);
        assert!(!w.iter().flatten().any(|&i| i == 3), "{w:?}");
        assert_eq!(w.len(), 1);
        let (l, linked) = point_links(&pts, w);
        assert_eq!(linked, 1);
        assert_eq!(l.len(), 3);
        assert!(l.iter().all(|t| t.contains(&3)));
    }
}
