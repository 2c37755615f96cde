//! O2R triplets: a region's dominant object joined to the four corners of the
//! region rectangle, four triangles, minus elongated ones (an interior angle above
//! the limit, paper: 160°) and degenerate ones (the dominant centroid on an edge of
//! the rectangle, as in a two-object region).

use crate::triplet::{max_angle_deg, triangle_area, Kind, Layout, Region, Triplet, Vertex};
use crate::MIN_AREA;

/// The O2R triplets of one region and how many of the four triangles were dropped.
pub fn region_o2r(
    r: &Region,
    index: u16,
    layout: &Layout,
    regions: &[Region],
    max_angle: f64,
) -> (Vec<Triplet>, usize) {
    let mut out = Vec::with_capacity(4);
    let mut dropped = 0;
    for k in 0..4u8 {
        let t = Triplet {
            kind: Kind::O2R,
            region: index,
            v: [Vertex::Centroid(r.dominant), Vertex::RegionCorner(index, k), Vertex::RegionCorner(index, (k + 1) % 4)],
        };
        let tri = layout.triangle(&t, regions);
        if triangle_area(&tri) < MIN_AREA || max_angle_deg(&tri) > max_angle {
            dropped += 1;
        } else {
            out.push(t);
        }
    }
    (out, dropped)
}
