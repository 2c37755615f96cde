//! The 32-d shape feature: occupancy of the model's unit box on a 4 × 2 × 4 grid
//! (x, y, z), each value the share of the cell inside the solid, estimated on
//! 4 × 4 × 4 samples per cell. Near features mean similar shapes: it is the shape.

use crate::shapes::{Shape, TriMesh};
use glam::Vec3;
use hierrel_scene::FEATURE_DIM;

/// Cells of the feature grid along x, y and z; their product is [`FEATURE_DIM`].
/// Feature index `(i * GRID[1] + j) * GRID[2] + k` is cell `(i, j, k)`, x outermost.
pub const GRID: [usize; 3] = [4, 2, 4];
const SUB: usize = 4;

/// Cell centres' sample points for cell `(i, j, k)` of the unit box.
fn samples(i: usize, j: usize, k: usize) -> impl Iterator<Item = Vec3> {
    let cell = Vec3::new(1.0 / GRID[0] as f32, 1.0 / GRID[1] as f32, 1.0 / GRID[2] as f32);
    let origin = Vec3::new(-0.5 + i as f32 * cell.x, j as f32 * cell.y, -0.5 + k as f32 * cell.z);
    (0..SUB * SUB * SUB).map(move |s| {
        let (a, b, c) = (s % SUB, (s / SUB) % SUB, s / (SUB * SUB));
        origin
            + cell
                * Vec3::new((a as f32 + 0.5) / SUB as f32, (b as f32 + 0.5) / SUB as f32, (c as f32 + 0.5) / SUB as f32)
    })
}

/// The feature from a membership test over the unit box.
pub fn occupancy(inside: impl Fn(Vec3) -> bool) -> [f32; FEATURE_DIM] {
    let mut f = [0.0; FEATURE_DIM];
    let mut n = 0;
    for i in 0..GRID[0] {
        for j in 0..GRID[1] {
            for k in 0..GRID[2] {
                let hits = samples(i, j, k).filter(|p| inside(*p)).count();
                f[n] = hits as f32 / (SUB * SUB * SUB) as f32;
                n += 1;
            }
        }
    }
    f
}

/// Feature of a model made of solids (already in the unit box).
pub fn shape_feature(parts: &[Shape]) -> [f32; FEATURE_DIM] {
    occupancy(|p| parts.iter().any(|s| s.contains(p)))
}

/// Feature of an arbitrary closed triangle mesh: normalised to the unit box, then
/// inside/outside by the parity of crossings of a +x ray (for real 3D-FUTURE
/// models without DiffuScene latents). An empty mesh gives zeros.
pub fn mesh_feature(mesh: &TriMesh) -> [f32; FEATURE_DIM] {
    let Some((lo, hi)) = mesh.bounds() else { return [0.0; FEATURE_DIM] };
    let ext = (hi - lo).max(Vec3::splat(1e-9));
    let to_unit = |p: Vec3| (p - lo) / ext - Vec3::new(0.5, 0.0, 0.5);
    let tris: Vec<[Vec3; 3]> = mesh
        .indices
        .chunks_exact(3)
        .filter_map(|t| {
            let g = |i: u32| mesh.positions.get(i as usize).map(|p| to_unit(Vec3::from(*p)));
            Some([g(t[0])?, g(t[1])?, g(t[2])?])
        })
        .collect();
    occupancy(|p| {
        let mut crossings = 0;
        for t in &tris {
            // Ray p + s·(1, 0, 0), s > 0, against the triangle, in the (y, z) plane.
            let (a, b, c) = (t[0], t[1], t[2]);
            let d = (b.y - a.y) * (c.z - a.z) - (c.y - a.y) * (b.z - a.z);
            if d.abs() < 1e-12 {
                continue;
            }
            let u = ((p.y - a.y) * (c.z - a.z) - (c.y - a.y) * (p.z - a.z)) / d;
            let v = ((b.y - a.y) * (p.z - a.z) - (p.y - a.y) * (b.z - a.z)) / d;
            if u < 0.0 || v < 0.0 || u + v > 1.0 {
                continue;
            }
            let x = a.x + u * (b.x - a.x) + v * (c.x - a.x);
            if x > p.x {
                crossings += 1;
            }
        }
        crossings % 2 == 1
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn full_box_and_mesh_agree() {
        let full = Shape::cuboid([-0.5, 0.0, -0.5], [0.5, 1.0, 0.5]);
        assert!(shape_feature(&[full]).iter().all(|v| *v == 1.0));
        let half = Shape::cuboid([-0.5, 0.0, -0.5], [0.0, 1.0, 0.5]);
        let f = shape_feature(&[half]);
        assert_eq!(f.iter().sum::<f32>(), 16.0);
        // The same solid as a closed mesh gives the same feature.
        let mut m = TriMesh::default();
        m.add_shape(&Shape::cuboid([-0.5, 0.0, -0.5], [0.0, 1.0, 0.5]));
        m.add_shape(&Shape::cuboid([0.49, 0.0, -0.5], [0.5, 0.01, -0.49])); // pins the bounds
        let g = mesh_feature(&m);
        let diff: f32 = f.iter().zip(g).map(|(a, b)| (a - b).abs()).sum();
        assert!(diff < 1.0, "{diff}");
    }
}
