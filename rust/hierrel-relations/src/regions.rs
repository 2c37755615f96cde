//! Functional regions: DBSCAN over a precomputed matrix of the paper's metric
//! `m_ij = d_ij + λ_giou · (1 − GIoU(b_i, b_j))`.

use crate::triplet::Region;
use crate::{TripletConfig, DEGENERATE_EXTENT};
use hierrel_scene::geometry::giou;
use hierrel_scene::SceneObject;

/// The pairwise metric matrix (row-major, `n × n`). `d_ij` is the ground-plane
/// centroid distance (squared if `cfg.squared_distance`), GIoU of the rotated
/// footprints.
pub fn metric_matrix(objects: &[SceneObject], cfg: &TripletConfig) -> Vec<f64> {
    let n = objects.len();
    let fps: Vec<_> = objects.iter().map(|o| o.footprint()).collect();
    let mut m = vec![0.0; n * n];
    for i in 0..n {
        for j in i + 1..n {
            let d2 = (fps[i].center - fps[j].center).length_squared();
            let d = if cfg.squared_distance { d2 } else { d2.sqrt() };
            let v = d + cfg.lambda_giou * (1.0 - giou(&fps[i], &fps[j]));
            m[i * n + j] = v;
            m[j * n + i] = v;
        }
    }
    m
}

/// DBSCAN on a precomputed matrix, scikit-learn's convention: a point is a core
/// point when at least `min_samples` points (itself included) lie within `eps`
/// (`m ≤ eps`). Returns a label per point: `Some(cluster)` or `None` for noise.
/// Clusters are numbered in order of their first (lowest-index) core point.
pub fn dbscan(matrix: &[f64], n: usize, eps: f64, min_samples: usize) -> Vec<Option<usize>> {
    let neighbours: Vec<Vec<usize>> =
        (0..n).map(|i| (0..n).filter(|&j| matrix[i * n + j] <= eps || i == j).collect()).collect();
    let core: Vec<bool> = neighbours.iter().map(|nb| nb.len() >= min_samples.max(1)).collect();
    let mut label: Vec<Option<usize>> = vec![None; n];
    let mut next = 0;
    for i in 0..n {
        if !core[i] || label[i].is_some() {
            continue;
        }
        label[i] = Some(next);
        let mut stack = vec![i];
        while let Some(p) = stack.pop() {
            for &q in &neighbours[p] {
                if label[q].is_none() {
                    label[q] = Some(next);
                    if core[q] {
                        stack.push(q);
                    }
                }
            }
        }
        next += 1;
    }
    label
}

/// Footprint area, the "size" that picks a region's dominant object (the paper's
/// "object with the largest size"): the bed, the sofa, the dining table — by volume a
/// tall wardrobe or wine cabinet would win over a dining table.
fn footprint_area(o: &SceneObject) -> f64 {
    4.0 * o.size[0] as f64 * o.size[2] as f64
}

/// The regions of a room and its noise objects (in no region). Noise objects get
/// no triplets: the paper defines regions as clusters.
pub fn regions(objects: &[SceneObject], cfg: &TripletConfig) -> (Vec<Region>, Vec<u16>) {
    let n = objects.len();
    let labels = dbscan(&metric_matrix(objects, cfg), n, cfg.eps, cfg.min_samples);
    let k = labels.iter().flatten().max().map_or(0, |m| m + 1);
    let mut out = Vec::with_capacity(k);
    for c in 0..k {
        let members: Vec<u16> = (0..n).filter(|&i| labels[i] == Some(c)).map(|i| i as u16).collect();
        let dominant = *members
            .iter()
            .max_by(|&&a, &&b| {
                footprint_area(&objects[a as usize]).total_cmp(&footprint_area(&objects[b as usize])).then(b.cmp(&a))
            })
            .unwrap_or(&members[0]);
        let pts: Vec<_> = members.iter().map(|&m| objects[m as usize].footprint().center).collect();
        let (lo, hi) = hierrel_scene::geometry::bounds(&pts);
        let (dlo, dhi) = objects[dominant as usize].footprint().aabb();
        let half = (dhi - dlo) * 0.5;
        let pad_for = |extent: f64, h: f64| if extent < DEGENERATE_EXTENT { h.max(0.1) as f32 } else { 0.0 };
        let pad = [pad_for(hi.x - lo.x, half.x), pad_for(hi.y - lo.y, half.y)];
        out.push(Region { members, dominant, pad });
    }
    let noise = (0..n).filter(|&i| labels[i].is_none()).map(|i| i as u16).collect();
    (out, noise)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dbscan_known_answers() {
        // Points on a line at 0, 1, 2, 10, 11 and 30: two clusters and one noise point.
        let xs: [f64; 6] = [0.0, 1.0, 2.0, 10.0, 11.0, 30.0];
        let n = xs.len();
        let m: Vec<f64> = (0..n * n).map(|k| (xs[k / n] - xs[k % n]).abs()).collect();
        let l = dbscan(&m, n, 1.5, 2);
        assert_eq!(l, vec![Some(0), Some(0), Some(0), Some(1), Some(1), None]);
        // min_samples 3: 10 and 11 have two points each within eps → noise.
        let l = dbscan(&m, n, 1.5, 3);
        assert_eq!(l, vec![Some(0), Some(0), Some(0), None, None, None]);
        assert!(dbscan(&[], 0, 1.0, 2).is_empty());
    }
}
