//! The scene model shared by every part of hierrel.
//!
//! A [`Scene`] is one room: its type, its floor plan (one or more simple polygons on
//! the ground plane, metres, centred on the floor's bounding-box centre as in
//! DiffuScene), its doors, and its objects. Each [`SceneObject`] has a class from
//! the room type's fixed list, half-extents, a centroid (y up), a yaw about the up
//! axis and a 32-d shape feature.

use crate::classes::RoomType;
use crate::geometry::{self, OrientedBox};
use glam::DVec2;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::fmt;

/// Dimension of the per-object shape feature.
pub const FEATURE_DIM: usize = 32;

/// Current version of the JSON formats written by [`crate::io`].
pub const FORMAT_VERSION: u32 = 1;

/// Where the objects' 32-d features come from.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum FeatureSource {
    /// No shape features yet: every feature is zero.
    #[default]
    Zero,
    /// Computed from the procedural mesh library's variant meshes.
    MeshLibrary {
        /// Name of the library (e.g. `hierrel-procedural-v1`, the procedural one).
        library: String,
    },
    /// DiffuScene's per-model latents (`raw_model_norm_pc_lat32.npz`).
    DiffusceneLatent,
    /// Read from a preprocessed data set that did not say.
    External,
}

/// A data-set split.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Split {
    /// Training rooms (`train`).
    Train,
    /// Validation rooms (`val`): training takes them too; only `test` is held out.
    Val,
    /// Held-out rooms (`test`): never trained on.
    Test,
}

/// One furniture object.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct SceneObject {
    /// Class name from the room type's list ([`RoomType::classes`]).
    pub class: String,
    /// Half-extents (x, y, z) in the object's local frame, metres.
    pub size: [f32; 3],
    /// Box centroid (x, y, z), y up, metres, relative to the floor-plan centre.
    pub position: [f32; 3],
    /// Rotation about the up axis, radians (ATISS convention).
    pub yaw: f32,
    /// Shape feature (see [`FeatureSource`]).
    #[serde(default = "zero_feature")]
    pub feature: [f32; FEATURE_DIM],
    /// The mesh it was built from or retrieved as, when known.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model_id: Option<String>,
}

fn zero_feature() -> [f32; FEATURE_DIM] {
    [0.0; FEATURE_DIM]
}

impl SceneObject {
    /// An object standing on the floor (bottom at y = 0) at `(x, z)` with half-extents
    /// `half`, turned by `yaw`, with a zero shape feature and no model.
    pub fn on_floor(class: &str, x: f32, z: f32, half: [f32; 3], yaw: f32) -> Self {
        Self {
            class: class.into(),
            size: half,
            position: [x, half[1], z],
            yaw,
            feature: [0.0; FEATURE_DIM],
            model_id: None,
        }
    }

    /// Ground-plane footprint as an oriented box.
    pub fn footprint(&self) -> OrientedBox {
        OrientedBox::new(
            DVec2::new(self.position[0] as f64, self.position[2] as f64),
            DVec2::new(self.size[0] as f64, self.size[2] as f64),
            self.yaw as f64,
        )
    }

    /// Vertical extent `(bottom, top)`.
    pub fn vertical_range(&self) -> (f64, f64) {
        let y = self.position[1] as f64;
        let h = self.size[1] as f64;
        (y - h, y + h)
    }

    /// True when the two boxes interpenetrate: ground-plane overlap (rotated IoU > 0)
    /// and vertical overlap, each beyond `tol` (metres of overlap / square metres).
    pub fn collides(&self, other: &SceneObject, tol: f64) -> bool {
        let (a0, a1) = self.vertical_range();
        let (b0, b1) = other.vertical_range();
        if a1.min(b1) - a0.max(b0) <= tol {
            return false;
        }
        geometry::box_intersection_area(&self.footprint(), &other.footprint()) > tol
    }
}

/// A door: the centre of its opening on the floor-plan boundary, its width, and
/// the unit normal pointing into the room (ground plane).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct Door {
    /// Centre of the opening on the floor-plan boundary, `[x, z]`, metres.
    pub center: [f32; 2],
    /// Width of the opening along the wall, metres (above 0, at most [`MAX_EXTENT`]).
    pub width: f32,
    /// Normal `[x, z]` pointing into the room; normalised wherever it is used, so only
    /// its direction counts.
    pub inward: [f32; 2],
}

impl Door {
    /// Depth (m) of the clearance zone in front of a door, into the room.
    pub const CLEARANCE_DEPTH_M: f64 = 1.0;
    /// Extra width (m) of the clearance zone on each side of the opening.
    pub const CLEARANCE_SIDE_M: f64 = 0.1;

    /// The zone that furniture keeps free in the data, the renders and the settle
    /// step: [`Door::clearance`] at [`Door::CLEARANCE_DEPTH_M`] and
    /// [`Door::CLEARANCE_SIDE_M`].
    pub fn clearance_zone(&self) -> OrientedBox {
        self.clearance(Self::CLEARANCE_DEPTH_M, Self::CLEARANCE_SIDE_M)
    }

    /// The clearance that must stay free of furniture: a rectangle inside the room,
    /// as wide as the door plus `side` on each side and `depth` deep.
    pub fn clearance(&self, depth: f64, side: f64) -> OrientedBox {
        let c = DVec2::new(self.center[0] as f64, self.center[1] as f64);
        let n = DVec2::new(self.inward[0] as f64, self.inward[1] as f64).normalize_or_zero();
        let yaw = n.x.atan2(n.y);
        OrientedBox::new(c + n * (depth * 0.5), DVec2::new(self.width as f64 * 0.5 + side, depth * 0.5), yaw)
    }
}

/// The floor plan: one or more simple, non-overlapping polygons whose union is the
/// floor (a synthetic room has one; a 3D-FRONT room has its floor mesh's triangles).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
pub struct FloorPlan {
    /// The polygons, each a ring of `[x, z]` vertices in metres (the last joins the
    /// first; either winding, [`FloorPlan::ccw`] makes them counter-clockwise).
    pub polygons: Vec<Vec<[f32; 2]>>,
}

/// The most rectangles [`FloorPlan::inner_rectangles`] returns.
pub const MAX_INNER_RECTANGLES: usize = 16;

/// The most distinct x (or z) coordinates of a floor outline
/// [`FloorPlan::inner_rectangles`] searches (its search grows with their fourth power);
/// a floor with more gets its bounding box.
const MAX_GRID_COORDINATES: usize = 17;

impl FloorPlan {
    /// The floor of the one polygon `poly` (`(x, z)` vertices, metres), stored in `f32`.
    pub fn from_polygon(poly: &[DVec2]) -> Self {
        Self { polygons: vec![poly.iter().map(|p| [p.x as f32, p.y as f32]).collect()] }
    }

    /// An L: the square `±half` with its (+x, +z) quarter missing (counter-clockwise).
    pub fn l_shape(half: f64) -> Self {
        let h = half;
        Self::from_polygon(&[
            DVec2::new(-h, -h),
            DVec2::new(h, -h),
            DVec2::new(h, 0.0),
            DVec2::new(0.0, 0.0),
            DVec2::new(0.0, h),
            DVec2::new(-h, h),
        ])
    }

    /// The axis-aligned rectangle from `lo` to `hi` (counter-clockwise).
    pub fn rectangle(lo: DVec2, hi: DVec2) -> Self {
        Self::from_polygon(&[lo, DVec2::new(hi.x, lo.y), hi, DVec2::new(lo.x, hi.y)])
    }

    /// The polygons in `f64`.
    pub fn polygons_f64(&self) -> Vec<Vec<DVec2>> {
        self.polygons.iter().map(|p| p.iter().map(|v| DVec2::new(v[0] as f64, v[1] as f64)).collect()).collect()
    }

    /// Floor area, square metres.
    pub fn area(&self) -> f64 {
        self.polygons_f64().iter().map(|p| geometry::area(p)).sum()
    }

    /// Bounding box `(min, max)` of all vertices.
    pub fn bounds(&self) -> (DVec2, DVec2) {
        let all: Vec<DVec2> = self.polygons_f64().into_iter().flatten().collect();
        geometry::bounds(&all)
    }

    /// True when `p` lies inside one of the polygons.
    pub fn contains(&self, p: DVec2) -> bool {
        self.polygons_f64().iter().any(|poly| geometry::point_in_polygon(p, poly))
    }

    /// Share of the box's area that lies on the floor, in `[0, 1]`.
    pub fn inside_fraction(&self, b: &OrientedBox) -> f64 {
        let a = b.area();
        if a <= geometry::EPS {
            return if self.contains(b.center) { 1.0 } else { 0.0 };
        }
        let corners = b.corners();
        let inside: f64 =
            self.polygons_f64().iter().map(|poly| geometry::area(&geometry::clip_by_convex(poly, &corners))).sum();
        (inside / a).clamp(0.0, 1.0)
    }

    /// The maximal axis-aligned rectangles `(min, max)` on a rectilinear floor (every
    /// outline edge along x or along z): the rectangles of the grid of its vertex
    /// coordinates that lie on the floor and that no other such rectangle contains —
    /// one for a rectangle, the two arms for an L. Any box that fits on such a floor
    /// along the axes fits in one of them. A floor with a slanted wall, more than
    /// 17 distinct coordinates along an axis, or none found, gives its bounding
    /// box alone. At most [`MAX_INNER_RECTANGLES`], largest first.
    pub fn inner_rectangles(&self) -> Vec<(DVec2, DVec2)> {
        self.maximal_rectangles(&[]).unwrap_or_else(|| vec![self.bounds()])
    }

    /// The maximal axis-aligned rectangles of the floor with the boxes `keep_out`
    /// (`(min, max)`, metres: door clearances) taken out of it, as
    /// [`FloorPlan::inner_rectangles`]: any box that fits on the floor along the axes
    /// without entering a keep-out box fits in one of them. Empty where the floor is
    /// not rectilinear (or the search gives up), and where nothing of it is left.
    pub fn rectangles_avoiding(&self, keep_out: &[(DVec2, DVec2)]) -> Vec<(DVec2, DVec2)> {
        self.maximal_rectangles(keep_out).unwrap_or_default()
    }

    fn maximal_rectangles(&self, keep_out: &[(DVec2, DVec2)]) -> Option<Vec<(DVec2, DVec2)>> {
        let edges = self.boundary_edges();
        let tol = 1e-4;
        if edges.is_empty() || edges.iter().any(|(a, b)| (a.x - b.x).abs() > tol && (a.y - b.y).abs() > tol) {
            return None;
        }
        let (lo, hi) = self.bounds();
        let axis = |f: fn(&DVec2) -> f64| {
            let mut v: Vec<f64> = edges.iter().flat_map(|(a, b)| [f(a), f(b)]).collect();
            v.extend(keep_out.iter().flat_map(|(a, b)| [f(a), f(b)]).map(|c| c.clamp(f(&lo), f(&hi))));
            v.sort_by(f64::total_cmp);
            v.dedup_by(|a, b| (*a - *b).abs() < tol);
            v
        };
        let (xs, zs) = (axis(|p| p.x), axis(|p| p.y));
        if xs.len() < 2 || zs.len() < 2 || xs.len() > MAX_GRID_COORDINATES || zs.len() > MAX_GRID_COORDINATES {
            return None;
        }
        let (nx, nz) = (xs.len() - 1, zs.len() - 1);
        let on = |i: usize, j: usize| {
            let p = DVec2::new(0.5 * (xs[i] + xs[i + 1]), 0.5 * (zs[j] + zs[j + 1]));
            self.contains(p) && !keep_out.iter().any(|(a, b)| p.x > a.x && p.x < b.x && p.y > a.y && p.y < b.y)
        };
        let cell: Vec<bool> = (0..nx * nz).map(|k| on(k % nx, k / nx)).collect();
        let full = |i0: usize, i1: usize, j0: usize, j1: usize| (j0..j1).all(|j| (i0..i1).all(|i| cell[j * nx + i]));
        let mut rects = Vec::new();
        for i0 in 0..nx {
            for i1 in i0 + 1..=nx {
                for j0 in 0..nz {
                    for j1 in j0 + 1..=nz {
                        if !full(i0, i1, j0, j1) {
                            continue;
                        }
                        // Maximal: no row or column can be added on any side.
                        let grows = (i0 > 0 && full(i0 - 1, i0, j0, j1))
                            || (i1 < nx && full(i1, i1 + 1, j0, j1))
                            || (j0 > 0 && full(i0, i1, j0 - 1, j0))
                            || (j1 < nz && full(i0, i1, j1, j1 + 1));
                        if !grows {
                            rects.push((DVec2::new(xs[i0], zs[j0]), DVec2::new(xs[i1], zs[j1])));
                        }
                    }
                }
            }
        }
        if rects.is_empty() {
            return None;
        }
        let area = |r: &(DVec2, DVec2)| (r.1.x - r.0.x) * (r.1.y - r.0.y);
        rects.sort_by(|a, b| area(b).total_cmp(&area(a)));
        rects.truncate(MAX_INNER_RECTANGLES);
        Some(rects)
    }

    /// The outline: edges used by exactly one polygon (shared edges between the
    /// triangles of a floor mesh cancel out), as segments.
    pub fn boundary_edges(&self) -> Vec<(DVec2, DVec2)> {
        let key = |p: DVec2| ((p.x * 1e4).round() as i64, (p.y * 1e4).round() as i64);
        type EdgeKey = ((i64, i64), (i64, i64));
        let mut count: HashMap<EdgeKey, usize> = HashMap::new();
        let polys = self.polygons_f64();
        for poly in &polys {
            for i in 0..poly.len() {
                let (a, b) = (key(poly[i]), key(poly[(i + 1) % poly.len()]));
                *count.entry(if a < b { (a, b) } else { (b, a) }).or_default() += 1;
            }
        }
        let mut out = Vec::new();
        for poly in &polys {
            for i in 0..poly.len() {
                let (pa, pb) = (poly[i], poly[(i + 1) % poly.len()]);
                let (a, b) = (key(pa), key(pb));
                if a != b && count[&if a < b { (a, b) } else { (b, a) }] == 1 {
                    out.push((pa, pb));
                }
            }
        }
        out
    }

    /// The same floor with every polygon counter-clockwise (the floor on the left of
    /// each edge).
    pub fn ccw(&self) -> FloorPlan {
        let polygons = self
            .polygons
            .iter()
            .zip(self.polygons_f64())
            .map(|(p, v)| {
                let mut p = p.clone();
                if geometry::signed_area(&v) < 0.0 {
                    p.reverse();
                }
                p
            })
            .collect();
        FloorPlan { polygons }
    }

    /// [`FloorPlan::boundary_edges`] oriented with the floor on their left (each
    /// polygon taken counter-clockwise), so `(−d.y, d.x)` of an edge `d` points in.
    pub fn boundary_edges_ccw(&self) -> Vec<(DVec2, DVec2)> {
        self.ccw().boundary_edges()
    }

    /// Triangles covering the floor: vertices (x, z) and index triples.
    pub fn triangulate(&self) -> (Vec<DVec2>, Vec<[usize; 3]>) {
        let mut verts = Vec::new();
        let mut faces = Vec::new();
        for poly in self.polygons_f64() {
            let base = verts.len();
            for t in geometry::triangulate_polygon(&poly) {
                faces.push([t[0] + base, t[1] + base, t[2] + base]);
            }
            verts.extend(poly);
        }
        (verts, faces)
    }
}

/// One room.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Scene {
    /// The room's id: non-empty, unique within a set, and the stem of its files
    /// ([`crate::io::file_stem`]).
    pub id: String,
    /// The room type; every object's class must be one of its classes.
    pub room_type: RoomType,
    /// The floor plan, metres, in the frame of the objects' positions.
    pub floor: FloorPlan,
    /// The doors, whose clearance zones furniture keeps free; empty (the default in a
    /// file) when none are known.
    #[serde(default)]
    pub doors: Vec<Door>,
    /// Ceiling height, metres.
    #[serde(default = "default_ceiling")]
    pub ceiling_height: f32,
    /// The furniture; metrics, settle reports and highlights name objects by their
    /// index here. May be empty.
    pub objects: Vec<SceneObject>,
    /// Where the objects' shape features come from (absent in a file:
    /// [`FeatureSource::Zero`]).
    #[serde(default)]
    pub feature_source: FeatureSource,
    /// The data-set split of the room; `None` (omitted in files) for a room in no
    /// split, such as a generated one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub split: Option<Split>,
}

/// The ceiling height of a room whose source gives none (ATISS/DiffuScene's
/// preprocessed rooms, 3D-FRONT rooms), metres: the usual height of 3D-FRONT's houses.
pub const DEFAULT_CEILING_M: f32 = 2.8;

fn default_ceiling() -> f32 {
    DEFAULT_CEILING_M
}

/// A problem with one field of one room.
#[derive(Debug, Clone, PartialEq)]
pub struct FieldError {
    /// Id of the room at fault.
    pub room: String,
    /// Path of the field within the room, e.g. `objects[2].size` or `floor.polygons[0]`.
    pub field: String,
    /// What the field must hold, usually with what was found.
    pub expected: String,
}

impl fmt::Display for FieldError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "room '{}', field '{}': {}", self.room, self.field, self.expected)
    }
}

impl std::error::Error for FieldError {}

/// Largest coordinate of a position or floor vertex, metres from the room centre.
pub const MAX_COORD: f32 = 100.0;
/// Largest full extent of an object, a door or the ceiling height, metres.
pub const MAX_EXTENT: f32 = 20.0;
/// Smallest full extent of an object, metres (sizes are half-extents: half of it).
pub const MIN_EXTENT: f32 = 0.001;

/// One object's numbers within physical ranges: positions within ±[`MAX_COORD`] m,
/// full extents from [`MIN_EXTENT`] to [`MAX_EXTENT`] m (the file holds
/// half-extents), a finite yaw and finite features. Else the field (`size`,
/// `position`, `yaw`, `feature`) and what was expected.
pub fn check_object(o: &SceneObject) -> Result<(), (&'static str, String)> {
    let (lo, hi) = (MIN_EXTENT / 2.0, MAX_EXTENT / 2.0);
    if o.size.iter().any(|s| !(*s >= lo && *s <= hi)) {
        return Err(("size", format!("three half-extents from {lo} to {hi} m, found {:?}", o.size)));
    }
    if o.position.iter().any(|s| !(s.is_finite() && s.abs() <= MAX_COORD)) {
        return Err(("position", format!("three coordinates within ±{MAX_COORD} m, found {:?}", o.position)));
    }
    if !o.yaw.is_finite() {
        return Err(("yaw", "a finite angle".into()));
    }
    if o.feature.iter().any(|s| !s.is_finite()) {
        return Err(("feature", "finite values".into()));
    }
    Ok(())
}

impl Scene {
    fn field_err(&self, field: impl Into<String>, expected: impl Into<String>) -> FieldError {
        FieldError { room: self.id.clone(), field: field.into(), expected: expected.into() }
    }

    /// Checks every field: classes from the room type's list, finite numbers,
    /// positive sizes, a floor of at least one polygon with positive area.
    pub fn validate(&self) -> Result<(), FieldError> {
        if self.id.trim().is_empty() {
            return Err(self.field_err("id", "a non-empty room id"));
        }
        if self.floor.polygons.is_empty() {
            return Err(self.field_err("floor.polygons", "at least one polygon"));
        }
        for (i, poly) in self.floor.polygons.iter().enumerate() {
            if poly.len() < 3 {
                return Err(self
                    .field_err(format!("floor.polygons[{i}]"), format!("at least 3 vertices, found {}", poly.len())));
            }
            if poly.iter().flatten().any(|v| !(v.is_finite() && v.abs() <= MAX_COORD)) {
                return Err(self.field_err(
                    format!("floor.polygons[{i}]"),
                    format!("finite coordinates within ±{MAX_COORD} m of the room centre"),
                ));
            }
        }
        if self.floor.area() <= 1e-9 {
            return Err(self.field_err("floor.polygons", "a floor of positive area"));
        }
        if !(self.ceiling_height > 0.0 && self.ceiling_height <= MAX_EXTENT) {
            return Err(self.field_err(
                "ceiling_height",
                format!("a height above 0 and at most {MAX_EXTENT} m, found {}", self.ceiling_height),
            ));
        }
        for (i, d) in self.doors.iter().enumerate() {
            let ok = d.center.iter().all(|v| v.is_finite() && v.abs() <= MAX_COORD)
                && d.inward.iter().all(|v| v.is_finite())
                && d.width > 0.0
                && d.width <= MAX_EXTENT;
            if !ok {
                return Err(self.field_err(
                    format!("doors[{i}]"),
                    format!("a centre within ±{MAX_COORD} m, a finite normal and a width above 0 and at most {MAX_EXTENT} m"),
                ));
            }
        }
        for (i, o) in self.objects.iter().enumerate() {
            if self.room_type.class_index(&o.class).is_none() {
                return Err(self.field_err(
                    format!("objects[{i}].class"),
                    format!(
                        "one of the {} classes of {} ({}), found '{}'",
                        self.room_type.classes().len(),
                        self.room_type,
                        self.room_type.classes().join(", "),
                        o.class
                    ),
                ));
            }
            check_object(o).map_err(|(field, expected)| self.field_err(format!("objects[{i}].{field}"), expected))?;
        }
        Ok(())
    }

    /// Number of objects of each class.
    pub fn class_counts(&self) -> HashMap<&str, usize> {
        let mut m = HashMap::new();
        for o in &self.objects {
            *m.entry(o.class.as_str()).or_default() += 1;
        }
        m
    }

    /// Index pairs of colliding objects (see [`SceneObject::collides`]).
    pub fn collisions(&self, tol: f64) -> Vec<(usize, usize)> {
        let mut out = Vec::new();
        for i in 0..self.objects.len() {
            for j in i + 1..self.objects.len() {
                if self.objects[i].collides(&self.objects[j], tol) {
                    out.push((i, j));
                }
            }
        }
        out
    }
}

/// Many rooms of one type, as written by `hierrel data synth` and importers.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SceneSet {
    /// The room type of every scene in the set (checked on reading).
    pub room_type: RoomType,
    /// Where the set's object features come from (absent in a file:
    /// [`FeatureSource::Zero`]); each scene records its own as well.
    #[serde(default)]
    pub feature_source: FeatureSource,
    /// How the set was made (generator and seed, import source...), free text.
    #[serde(default)]
    pub provenance: String,
    /// The rooms, each with an id of its own.
    pub scenes: Vec<Scene>,
}

impl SceneSet {
    /// The scenes of one split.
    pub fn split(&self, split: Split) -> impl Iterator<Item = &Scene> {
        self.scenes.iter().filter(move |s| s.split == Some(split))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: (DVec2, DVec2), b: (DVec2, DVec2)) -> bool {
        a.0.distance(b.0) < 1e-5 && a.1.distance(b.1) < 1e-5
    }

    #[test]
    fn inner_rectangles_of_rectangles_ls_and_slanted_floors() {
        let r = FloorPlan::rectangle(DVec2::new(-2.0, -1.5), DVec2::new(2.0, 1.5));
        let got = r.inner_rectangles();
        assert!(got.len() == 1 && close(got[0], (DVec2::new(-2.0, -1.5), DVec2::new(2.0, 1.5))), "{got:?}");
        // The L of half-size 2 (the notch is x > 0, z > 0): its two arms, not the box.
        let got = FloorPlan::l_shape(2.0).inner_rectangles();
        assert_eq!(got.len(), 2, "{got:?}");
        let arms = [(DVec2::new(-2.0, -2.0), DVec2::new(2.0, 0.0)), (DVec2::new(-2.0, -2.0), DVec2::new(0.0, 2.0))];
        assert!(arms.iter().all(|a| got.iter().any(|g| close(*g, *a))), "{got:?}");
        // The same rectangle as two triangles (a floor mesh): the shared diagonal is not
        // an outline edge, so the floor is still one rectangle.
        let (a, b, c, d) = (DVec2::new(0.0, 0.0), DVec2::new(3.0, 0.0), DVec2::new(3.0, 2.0), DVec2::new(0.0, 2.0));
        let mesh = FloorPlan {
            polygons: vec![vec![[0.0, 0.0], [3.0, 0.0], [3.0, 2.0]], vec![[0.0, 0.0], [3.0, 2.0], [0.0, 2.0]]],
        };
        let got = mesh.inner_rectangles();
        assert!(got.len() == 1 && close(got[0], (a, c)), "{got:?}");
        // A slanted wall: the bounding box alone.
        let slanted = FloorPlan::from_polygon(&[a, b, DVec2::new(2.0, 2.0), d]);
        let got = slanted.inner_rectangles();
        assert!(got.len() == 1 && close(got[0], slanted.bounds()), "{got:?}");
    }

    #[test]
    fn rectangles_avoiding_a_door_clearance() {
        // A 4 × 3 m room with a door's clearance (1 m wide, 1 m deep) in the middle of
        // its south wall: the strip beyond it and the two sides of it, full depth.
        let r = FloorPlan::rectangle(DVec2::new(-2.0, -1.5), DVec2::new(2.0, 1.5));
        let zone = (DVec2::new(-0.5, -1.5), DVec2::new(0.5, -0.5));
        let got = r.rectangles_avoiding(&[zone]);
        let want = [
            (DVec2::new(-2.0, -0.5), DVec2::new(2.0, 1.5)),
            (DVec2::new(-2.0, -1.5), DVec2::new(-0.5, 1.5)),
            (DVec2::new(0.5, -1.5), DVec2::new(2.0, 1.5)),
        ];
        assert_eq!(got.len(), 3, "{got:?}");
        assert!(want.iter().all(|w| got.iter().any(|g| close(*g, *w))), "{got:?}");
        // Nothing kept out: the inner rectangles; a zone reaching past the wall is cut at it.
        assert_eq!(r.rectangles_avoiding(&[]), r.inner_rectangles());
        let past = (DVec2::new(-0.5, -2.5), DVec2::new(0.5, -0.5));
        assert_eq!(r.rectangles_avoiding(&[past]).len(), 3);
        // No rectangle on a slanted floor, and none where the zone covers the floor.
        let slanted =
            FloorPlan::from_polygon(&[DVec2::ZERO, DVec2::new(3.0, 0.0), DVec2::new(2.0, 2.0), DVec2::new(0.0, 2.0)]);
        assert!(slanted.rectangles_avoiding(&[zone]).is_empty());
        assert!(r.rectangles_avoiding(&[(DVec2::splat(-3.0), DVec2::splat(3.0))]).is_empty());
    }
}
