//! A room as a glTF 2.0 binary: the floor from the floor polygons, walls with the
//! door openings, and every object as its retrieved library mesh scaled to its box.
//!
//! Y-up as glTF requires (the scene frame already is). Node names are
//! `<index>-<class>`; each object node's `extras` carry `class`, `model_id`,
//! `feature` and `size`. Objects whose class has no model in the library become a
//! grey box (and a warning).

use crate::glb::{GlbBuilder, Material, Node};
use crate::library::{Library, RetrievalMode};
use crate::shapes::{Shape, TriMesh};
use glam::{DVec2, Vec3};
use hierrel_scene::Scene;
use serde_json::json;
use std::collections::HashMap;

/// Height of door openings, metres.
pub const DOOR_HEIGHT: f32 = 2.1;

/// What an export did.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ExportReport {
    /// Model id used per object, `None` for a fallback box.
    pub models: Vec<Option<String>>,
    /// Why objects were drawn as grey boxes (no model of the class in the library,
    /// or a model whose mesh could not be read), each naming the object's index and class.
    pub warnings: Vec<String>,
}

fn floor_mesh(scene: &Scene) -> TriMesh {
    let (verts, faces) = scene.floor.triangulate();
    let mut m = TriMesh::default();
    for f in faces {
        let p = |i: usize| Vec3::new(verts[i].x as f32, 0.0, verts[i].y as f32);
        // Counter-clockwise in (x, z) seen from +y is clockwise in glTF's view from
        // above (x right, z towards the viewer): flip so the normal points up.
        m.tri(p(f[0]), p(f[2]), p(f[1]));
    }
    m
}

/// Wall quads along the floor outline, with openings where doors are.
fn wall_mesh(scene: &Scene) -> TriMesh {
    let h = scene.ceiling_height;
    let mut m = TriMesh::default();
    let quad = |m: &mut TriMesh, a: DVec2, b: DVec2, y0: f32, y1: f32| {
        let (a3, b3) = (Vec3::new(a.x as f32, 0.0, a.y as f32), Vec3::new(b.x as f32, 0.0, b.y as f32));
        m.quad(a3 + Vec3::Y * y0, b3 + Vec3::Y * y0, b3 + Vec3::Y * y1, a3 + Vec3::Y * y1);
    };
    for (a, b) in scene.floor.boundary_edges() {
        let dir = b - a;
        let len = dir.length();
        if len < 1e-6 {
            continue;
        }
        let d = dir / len;
        // Door openings on this edge, as arc-length intervals.
        let mut cuts: Vec<(f64, f64)> = scene
            .doors
            .iter()
            .filter_map(|door| {
                let c = DVec2::new(door.center[0] as f64, door.center[1] as f64);
                let t = (c - a).dot(d);
                let off = (c - a - d * t).length();
                (off < 0.05 && t > -0.01 && t < len + 0.01).then(|| {
                    let w = door.width as f64 * 0.5;
                    ((t - w).max(0.0), (t + w).min(len))
                })
            })
            .collect();
        cuts.sort_by(|x, y| x.0.total_cmp(&y.0));
        let mut t = 0.0;
        for (s, e) in cuts {
            if s > t {
                quad(&mut m, a + d * t, a + d * s, 0.0, h);
            }
            quad(&mut m, a + d * s, a + d * e, DOOR_HEIGHT.min(h), h);
            t = e.max(t);
        }
        if t < len {
            quad(&mut m, a + d * t, b, 0.0, h);
        }
    }
    m
}

/// Writes `scene` as a `.glb`, each object as the `library` model named by its
/// `model_id` if the library has it, else the nearest by `mode`.
pub fn export_glb(scene: &Scene, library: &Library, mode: RetrievalMode) -> (Vec<u8>, ExportReport) {
    let mut b = GlbBuilder::new();
    let mut report = ExportReport::default();
    let mut mat_ids: HashMap<String, usize> = HashMap::new();
    let mut mat =
        |b: &mut GlbBuilder, m: &Material| *mat_ids.entry(m.name.clone()).or_insert_with(|| b.add_material(m));
    let floor_mat = mat(
        &mut b,
        &Material { name: "floor".into(), base_color: [0.62, 0.52, 0.42, 1.0], metallic: 0.0, roughness: 0.8 },
    );
    let wall_mat = mat(
        &mut b,
        &Material { name: "wall".into(), base_color: [0.93, 0.92, 0.89, 1.0], metallic: 0.0, roughness: 0.9 },
    );
    let box_mat = mat(
        &mut b,
        &Material { name: "fallback-box".into(), base_color: [0.5, 0.5, 0.5, 1.0], metallic: 0.0, roughness: 0.7 },
    );
    let mut children = Vec::new();
    let identity = |name: &str, mesh: usize| Node { name: name.into(), mesh: Some(mesh), ..Default::default() };
    let fm = b.add_mesh("floor", &[(floor_mesh(scene), floor_mat)]);
    children.push(b.add_node(&identity("floor", fm)));
    let wm = b.add_mesh("walls", &[(wall_mesh(scene), wall_mat)]);
    children.push(b.add_node(&identity("walls", wm)));
    let mut mesh_of_model: HashMap<usize, usize> = HashMap::new();
    let mut box_mesh: Option<usize> = None;
    for (i, o) in scene.objects.iter().enumerate() {
        let full = [o.size[0] * 2.0, o.size[1] * 2.0, o.size[2] * 2.0];
        let pick =
            o.model_id.as_deref().and_then(|id| library.find(id)).filter(|&k| library.models[k].class == o.class);
        let pick = pick.or_else(|| library.retrieve(&o.class, &o.feature, full, mode));
        // A model whose mesh cannot be read (a 3D-FUTURE OBJ broken since the library
        // was opened) is drawn as a box, with the reason.
        let pick = pick.and_then(|k| match library.mesh(k) {
            Ok(m) => Some((k, m)),
            Err(e) => {
                report.warnings.push(format!("object {i} ({}): model '{}': {e}", o.class, library.models[k].model_id));
                None
            }
        });
        let (mesh, ext, base) = match pick {
            Some((k, model_mesh)) => {
                let mesh = match mesh_of_model.get(&k) {
                    Some(m) => *m,
                    None => {
                        let prims: Vec<(TriMesh, usize)> =
                            model_mesh.iter().map(|(t, m)| (t.clone(), mat(&mut b, m))).collect();
                        let m = b.add_mesh(&library.models[k].model_id, &prims);
                        mesh_of_model.insert(k, m);
                        m
                    }
                };
                // Scale the model's own bounds onto the object's box.
                let (lo, hi) = model_mesh
                    .iter()
                    .filter_map(|(t, _)| t.bounds())
                    .fold((Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)), |(a, b), (l, h)| (a.min(l), b.max(h)));
                report.models.push(Some(library.models[k].model_id.clone()));
                (mesh, (hi - lo).max(Vec3::splat(1e-6)), Vec3::new((lo.x + hi.x) * 0.5, lo.y, (lo.z + hi.z) * 0.5))
            }
            None => {
                report.warnings.push(format!(
                    "object {i} ({}): no '{}' model in library '{}', drawn as a box",
                    o.class, o.class, library.name
                ));
                report.models.push(None);
                let m = *box_mesh.get_or_insert_with(|| {
                    let mut t = TriMesh::default();
                    t.add_shape(&Shape::cuboid([-0.5, 0.0, -0.5], [0.5, 1.0, 0.5]));
                    b.add_mesh("fallback-box", &[(t, box_mat)])
                });
                (m, Vec3::ONE, Vec3::ZERO)
            }
        };
        let scale = Vec3::from(full) / ext;
        let (s, c) = (o.yaw * 0.5).sin_cos();
        // The mesh's bottom centre goes to the box's bottom centre.
        let rot = glam::Quat::from_xyzw(0.0, s, 0.0, c);
        let bottom = Vec3::new(o.position[0], o.position[1] - o.size[1], o.position[2]);
        let t = bottom - rot * (base * scale);
        children.push(b.add_node(&Node {
            name: format!("{i:02}-{}", o.class),
            mesh: Some(mesh),
            translation: t.into(),
            rotation: [0.0, s, 0.0, c],
            scale: scale.into(),
            children: vec![],
            extras: Some(
                json!({"class": o.class, "model_id": report.models[i], "feature": o.feature.to_vec(), "size": o.size}),
            ),
        }));
    }
    let root = b.add_node(&Node {
        name: scene.id.clone(),
        children,
        extras: Some(json!({"room_type": scene.room_type.name(), "library": library.name})),
        ..Default::default()
    });
    (b.finish(&[root]), report)
}
