//! Solid primitives and triangle meshes.
//!
//! Models are built in a unit box — x and z in [-0.5, 0.5], y in [0, 1], front
//! towards +z like 3D-FUTURE models — and scaled to an object's box on export.

use glam::Vec3;

/// A solid part of a model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    /// Axis-aligned box from `min` to `max`.
    Cuboid {
        /// Corner with the smallest x, y and z (unit-box coordinates).
        min: Vec3,
        /// Corner with the largest x, y and z (unit-box coordinates).
        max: Vec3,
    },
    /// Vertical cylinder (or cone frustum) on `base`, radii at bottom and top.
    Cylinder {
        /// Centre of the bottom disc (unit-box coordinates).
        base: Vec3,
        /// Distance along +y from `base` to the top disc (unit-box units).
        height: f32,
        /// Radius of the bottom disc.
        r_bottom: f32,
        /// Radius of the top disc (0 makes a cone).
        r_top: f32,
    },
}

impl Shape {
    /// A [`Shape::Cuboid`] from its min and max corners as `[x, y, z]`.
    pub fn cuboid(min: [f32; 3], max: [f32; 3]) -> Self {
        Shape::Cuboid { min: Vec3::from(min), max: Vec3::from(max) }
    }
    /// A [`Shape::Cylinder`] on the bottom-disc centre `base`, rising `height` along +y.
    pub fn cylinder(base: [f32; 3], height: f32, r_bottom: f32, r_top: f32) -> Self {
        Shape::Cylinder { base: Vec3::from(base), height, r_bottom, r_top }
    }

    /// True when `p` lies inside the solid.
    pub fn contains(&self, p: Vec3) -> bool {
        match *self {
            Shape::Cuboid { min, max } => p.cmpge(min).all() && p.cmple(max).all(),
            Shape::Cylinder { base, height, r_bottom, r_top } => {
                let t = (p.y - base.y) / height.max(1e-9);
                if !(0.0..=1.0).contains(&t) {
                    return false;
                }
                let r = r_bottom + (r_top - r_bottom) * t;
                let (dx, dz) = (p.x - base.x, p.z - base.z);
                dx * dx + dz * dz <= r * r
            }
        }
    }
}

/// An indexed triangle mesh with per-vertex normals (flat shaded).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TriMesh {
    /// Vertex positions `[x, y, z]` in the mesh's own frame (unit-box coordinates
    /// for procedural models, metres for 3D-FUTURE OBJs and room geometry).
    pub positions: Vec<[f32; 3]>,
    /// One unit normal per vertex, parallel to `positions` (zero for a degenerate face).
    pub normals: Vec<[f32; 3]>,
    /// Triangles as index triples into `positions`, counter-clockwise seen from the front.
    pub indices: Vec<u32>,
}

impl TriMesh {
    /// Adds a flat quad `a, b, c, d` (counter-clockwise seen from its front).
    pub fn quad(&mut self, a: Vec3, b: Vec3, c: Vec3, d: Vec3) {
        let n = (b - a).cross(c - a).normalize_or_zero();
        let base = self.positions.len() as u32;
        for p in [a, b, c, d] {
            self.positions.push(p.into());
            self.normals.push(n.into());
        }
        self.indices.extend([base, base + 1, base + 2, base, base + 2, base + 3]);
    }

    /// Adds a flat triangle.
    pub fn tri(&mut self, a: Vec3, b: Vec3, c: Vec3) {
        let n = (b - a).cross(c - a).normalize_or_zero();
        let base = self.positions.len() as u32;
        for p in [a, b, c] {
            self.positions.push(p.into());
            self.normals.push(n.into());
        }
        self.indices.extend([base, base + 1, base + 2]);
    }

    /// Appends the surface of a solid.
    pub fn add_shape(&mut self, s: &Shape) {
        match *s {
            Shape::Cuboid { min: lo, max: hi } => {
                let v = |x: bool, y: bool, z: bool| {
                    Vec3::new(if x { hi.x } else { lo.x }, if y { hi.y } else { lo.y }, if z { hi.z } else { lo.z })
                };
                let (f, t) = (false, true);
                self.quad(v(f, f, t), v(t, f, t), v(t, t, t), v(f, t, t)); // +z
                self.quad(v(t, f, f), v(f, f, f), v(f, t, f), v(t, t, f)); // -z
                self.quad(v(t, f, t), v(t, f, f), v(t, t, f), v(t, t, t)); // +x
                self.quad(v(f, f, f), v(f, f, t), v(f, t, t), v(f, t, f)); // -x
                self.quad(v(f, t, t), v(t, t, t), v(t, t, f), v(f, t, f)); // +y
                self.quad(v(f, f, f), v(t, f, f), v(t, f, t), v(f, f, t)); // -y
            }
            Shape::Cylinder { base, height, r_bottom, r_top } => {
                let n = 24;
                let ring = |r: f32, y: f32, k: usize| {
                    let a = k as f32 / n as f32 * std::f32::consts::TAU;
                    base + Vec3::new(r * a.cos(), y, -r * a.sin())
                };
                for k in 0..n {
                    let (b0, b1) = (ring(r_bottom, 0.0, k), ring(r_bottom, 0.0, k + 1));
                    let (t0, t1) = (ring(r_top, height, k), ring(r_top, height, k + 1));
                    self.quad(b0, b1, t1, t0);
                    self.tri(base + Vec3::Y * height, t0, t1);
                    self.tri(base, b1, b0);
                }
            }
        }
    }

    /// Axis-aligned bounds, `None` when empty.
    pub fn bounds(&self) -> Option<(Vec3, Vec3)> {
        let mut it = self.positions.iter().map(|p| Vec3::from(*p));
        let first = it.next()?;
        Some(it.fold((first, first), |(lo, hi), p| (lo.min(p), hi.max(p))))
    }
}
