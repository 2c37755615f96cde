//! Furniture libraries — the procedural one shipped in `assets/library`, or a real
//! 3D-FUTURE folder — and retrieval by feature.

use crate::catalog::{variants, MATERIALS};
use crate::feature::{mesh_feature, occupancy};
use crate::glb::{read_glb, GlbBuilder, Material, Node};
use crate::shapes::TriMesh;
use glam::Vec3;
use hierrel_scene::{RoomType, FEATURE_DIM};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// File name of a library folder's index (a [`LibraryIndex`] as JSON).
pub const INDEX_FILE: &str = "index.json";
/// Value of a library index's `format` field; [`Library::open`] rejects any other.
pub const LIBRARY_FORMAT: &str = "hierrel.library";
/// Name of the procedural library (recorded as the synthetic data's feature source).
pub const PROCEDURAL_NAME: &str = "hierrel-procedural-v1";

/// One model of a library index.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelEntry {
    /// Id unique in the library: `hp-<class>-<variant>` for procedural models, the
    /// model folder's name for 3D-FUTURE.
    pub model_id: String,
    /// Scene object class the model furnishes (see `hierrel_scene::classes`).
    pub class: String,
    /// Variant name for procedural models, the raw 3D-FUTURE category for real ones;
    /// empty when the index gives none.
    #[serde(default)]
    pub variant: String,
    /// Full extents of the model's own bounding box, metres (procedural: the unit box).
    pub extents: [f32; 3],
    /// Shape feature retrieval compares ([`crate::feature`]; DiffuScene's latent for
    /// a 3D-FUTURE model that has one).
    pub feature: [f32; FEATURE_DIM],
    /// The mesh file, relative to the library folder.
    pub file: String,
}

/// A library folder's `index.json`: what [`build_procedural`] writes and
/// [`Library::open`] reads.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LibraryIndex {
    /// Always [`LIBRARY_FORMAT`].
    pub format: String,
    /// Version of the index layout; [`build_procedural`] writes 1 (not checked on reading).
    pub version: u32,
    /// Library name, shown in reports and recorded in exported rooms.
    pub name: String,
    /// Every model of the library, mesh files relative to the folder.
    pub models: Vec<ModelEntry>,
}

/// A model's geometry: primitives with materials, in the model's own frame.
pub type ModelMesh = Vec<(TriMesh, Material)>;

/// A model's geometry in a library: held from the start, or read from its OBJ the
/// first time it is asked for (a 3D-FUTURE folder: opening it reads no mesh).
#[derive(Debug, Clone, Default)]
struct MeshSlot {
    loaded: OnceLock<Result<ModelMesh, String>>,
    obj: Option<PathBuf>,
}

impl MeshSlot {
    fn held(mesh: ModelMesh) -> Self {
        Self { loaded: OnceLock::from(Ok(mesh)), obj: None }
    }
    fn lazy(obj: PathBuf) -> Self {
        Self { loaded: OnceLock::new(), obj: Some(obj) }
    }
}

/// A loaded library.
#[derive(Debug, Clone, Default)]
pub struct Library {
    /// Library name ([`PROCEDURAL_NAME`], the index's name, or `3D-FUTURE <folder>`).
    pub name: String,
    /// The models that loaded; a model's position here is its index `k` in
    /// [`Library::mesh`], [`Library::find`] and [`Library::retrieve`].
    pub models: Vec<ModelEntry>,
    meshes: Vec<MeshSlot>,
    by_class: HashMap<String, Vec<usize>>,
}

/// A procedural model: class, variant, id, normalised meshes, feature.
pub struct ProceduralModel {
    /// Scene object class.
    pub class: &'static str,
    /// Variant name within the class (see [`crate::catalog::variants`]).
    pub variant: &'static str,
    /// `hp-<class>-<variant>`.
    pub model_id: String,
    /// One primitive per material, positions in the unit box.
    pub mesh: ModelMesh,
    /// Occupancy feature of the variant's solids.
    pub feature: [f32; FEATURE_DIM],
}

fn material(i: usize) -> Material {
    let (name, base_color, metallic, roughness) = MATERIALS[i];
    Material { name: name.to_string(), base_color, metallic, roughness }
}

/// Every procedural model, deterministic: each variant's parts meshed per material,
/// normalised to the unit box (x, z in [-0.5, 0.5], y in [0, 1]), with its feature.
pub fn procedural_models() -> Vec<ProceduralModel> {
    let mut out = Vec::new();
    for class in hierrel_scene::classes::all_classes() {
        for (variant, parts) in variants(class) {
            let mut all = TriMesh::default();
            for (s, _) in &parts {
                all.add_shape(s);
            }
            let Some((lo, hi)) = all.bounds() else { continue };
            let ext = (hi - lo).max(Vec3::splat(1e-6));
            let norm = |p: [f32; 3]| -> [f32; 3] { ((Vec3::from(p) - lo) / ext - Vec3::new(0.5, 0.0, 0.5)).into() };
            let mut by_mat: Vec<(TriMesh, Material)> = Vec::new();
            for (s, m) in &parts {
                let mut t = TriMesh::default();
                t.add_shape(s);
                t.positions = t.positions.into_iter().map(norm).collect();
                match by_mat.iter_mut().find(|(_, mm)| mm.name == MATERIALS[*m].0) {
                    Some((acc, _)) => {
                        let base = acc.positions.len() as u32;
                        acc.positions.extend(t.positions);
                        acc.normals.extend(t.normals);
                        acc.indices.extend(t.indices.iter().map(|i| i + base));
                    }
                    None => by_mat.push((t, material(*m))),
                }
            }
            let feature = occupancy(|p| {
                let q = lo + (p + Vec3::new(0.5, 0.0, 0.5)) * ext;
                parts.iter().any(|(s, _)| s.contains(q))
            });
            out.push(ProceduralModel {
                class,
                variant,
                model_id: format!("hp-{class}-{variant}"),
                mesh: by_mat,
                feature,
            });
        }
    }
    out
}

/// Writes the procedural library: `models/<id>.glb` and `index.json`.
pub fn build_procedural(dir: &Path) -> Result<LibraryIndex, String> {
    let mut models = Vec::new();
    for m in procedural_models() {
        let file = format!("models/{}.glb", m.model_id);
        let mut b = GlbBuilder::new();
        let prims: Vec<(TriMesh, usize)> = m.mesh.iter().map(|(t, mat)| (t.clone(), b.add_material(mat))).collect();
        let mesh = b.add_mesh(&m.model_id, &prims);
        let node = b.add_node(&Node {
            name: m.model_id.clone(),
            mesh: Some(mesh),
            extras: Some(serde_json::json!({"class": m.class, "variant": m.variant, "feature": m.feature.to_vec()})),
            ..Default::default()
        });
        hierrel_scene::io::atomic_write(&dir.join(&file), &b.finish(&[node])).map_err(|e| e.to_string())?;
        models.push(ModelEntry {
            model_id: m.model_id,
            class: m.class.into(),
            variant: m.variant.into(),
            extents: [1.0; 3],
            feature: m.feature,
            file,
        });
    }
    let index = LibraryIndex { format: LIBRARY_FORMAT.into(), version: 1, name: PROCEDURAL_NAME.into(), models };
    let text = serde_json::to_string_pretty(&index).map_err(|e| e.to_string())?;
    hierrel_scene::io::atomic_write(&dir.join(INDEX_FILE), text.as_bytes()).map_err(|e| e.to_string())?;
    Ok(index)
}

/// How to rank candidates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum RetrievalMode {
    /// Nearest shape feature (L2).
    #[default]
    Feature,
    /// Nearest extents ratio (log-size distance).
    Size,
    /// Feature distance plus size distance.
    FeatureAndSize,
}

impl std::str::FromStr for RetrievalMode {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "feature" => Ok(Self::Feature),
            "size" => Ok(Self::Size),
            "feature-size" | "feature+size" => Ok(Self::FeatureAndSize),
            _ => Err(format!("unknown retrieval mode '{s}': expected feature, size or feature-size")),
        }
    }
}

impl Library {
    fn from_parts(name: String, models: Vec<ModelEntry>, meshes: Vec<ModelMesh>) -> Self {
        Self::from_slots(name, models, meshes.into_iter().map(MeshSlot::held).collect())
    }

    fn from_slots(name: String, models: Vec<ModelEntry>, meshes: Vec<MeshSlot>) -> Self {
        let mut by_class: HashMap<String, Vec<usize>> = HashMap::new();
        for (i, m) in models.iter().enumerate() {
            by_class.entry(m.class.clone()).or_default().push(i);
        }
        Self { name, models, meshes, by_class }
    }

    /// The geometry of model `k` (read from its OBJ on first use for a 3D-FUTURE
    /// folder); an error names the file and what is wrong with it.
    pub fn mesh(&self, k: usize) -> Result<&ModelMesh, String> {
        let slot = self.meshes.get(k).ok_or_else(|| format!("library '{}' has no model {k}", self.name))?;
        let loaded = slot.loaded.get_or_init(|| {
            let Some(obj) = &slot.obj else { return Err("no mesh".into()) };
            Ok(vec![(read_model_obj(obj)?, future_material(&self.models[k].model_id))])
        });
        loaded.as_ref().map_err(|e| e.clone())
    }

    /// The procedural library built in memory (what `assets/library` holds).
    pub fn procedural() -> Self {
        let (models, meshes) = procedural_models()
            .into_iter()
            .map(|m| {
                let e = ModelEntry {
                    file: format!("models/{}.glb", m.model_id),
                    model_id: m.model_id,
                    class: m.class.into(),
                    variant: m.variant.into(),
                    extents: [1.0; 3],
                    feature: m.feature,
                };
                (e, m.mesh)
            })
            .unzip();
        Self::from_parts(PROCEDURAL_NAME.into(), models, meshes)
    }

    /// Opens a library folder with `index.json`. Models whose mesh is missing or
    /// broken are reported (one message per model) and left out; the rest loads.
    pub fn open(dir: &Path) -> Result<(Self, Vec<String>), String> {
        let path = dir.join(INDEX_FILE);
        let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        let index: LibraryIndex =
            serde_json::from_str(&text).map_err(|e| format!("{}: not a library index: {e}", path.display()))?;
        if index.format != LIBRARY_FORMAT {
            return Err(format!(
                "{}: field 'format': expected {LIBRARY_FORMAT}, found {}",
                path.display(),
                index.format
            ));
        }
        let mut warnings = Vec::new();
        let (mut models, mut meshes) = (Vec::new(), Vec::new());
        for m in index.models {
            let file: PathBuf = dir.join(&m.file);
            match std::fs::read(&file).map_err(|e| e.to_string()).and_then(|b| read_glb(&b)) {
                Ok(mesh) if !mesh.is_empty() => {
                    models.push(m);
                    meshes.push(mesh);
                }
                Ok(_) => warnings.push(format!("{}: model '{}' has no geometry; left out", file.display(), m.model_id)),
                Err(e) => warnings.push(format!("{}: model '{}': {e}; left out", file.display(), m.model_id)),
            }
        }
        Ok((Self::from_parts(index.name, models, meshes), warnings))
    }

    /// Opens a real 3D-FUTURE folder (`model_info.json` + `<model_id>/raw_model.obj`)
    /// for `room`: classes by the ATISS mapping, features from DiffuScene's latents
    /// when present, else computed from the mesh. Boxes and features are cached
    /// beside the boxes of `data import-front` ([`hierrel_data::future::BoxCache`],
    /// keyed by each OBJ's size and modification time), so a second open reads no
    /// OBJ; meshes are read when a room is exported. Broken models are reported and
    /// left out.
    pub fn open_future(dir: &Path, room: RoomType) -> Result<(Self, Vec<String>), String> {
        let info_path = dir.join("model_info.json");
        let text = std::fs::read_to_string(&info_path).map_err(|e| format!("{}: {e}", info_path.display()))?;
        let info: Vec<serde_json::Value> =
            serde_json::from_str(&text).map_err(|e| format!("{}: not a JSON list: {e}", info_path.display()))?;
        let mut warnings = Vec::new();
        let mut cache = hierrel_data::future::BoxCache::open(dir);
        let (mut models, mut meshes) = (Vec::new(), Vec::new());
        for (i, m) in info.iter().enumerate() {
            let (Some(id), cat) =
                (m.get("model_id").and_then(|v| v.as_str()), m.get("category").and_then(|v| v.as_str()))
            else {
                warnings.push(format!("{}: entry [{i}] has no 'model_id'; left out", info_path.display()));
                continue;
            };
            let Some(class) = cat.and_then(|c| hierrel_scene_category(room, c)) else { continue };
            let summary = cache.mesh_summary(id, |obj| {
                let mesh = read_model_obj(obj)?;
                let (lo, hi) = mesh.bounds().unwrap_or_default();
                Ok(hierrel_data::future::MeshSummary {
                    min: lo.into(),
                    max: hi.into(),
                    feature: mesh_feature(&mesh).to_vec(),
                })
            });
            let summary = match summary {
                Ok(s) => s,
                Err(e) => {
                    warnings.push(format!("{e}; model '{id}' left out"));
                    continue;
                }
            };
            let mut feature = [0.0f32; FEATURE_DIM];
            feature.copy_from_slice(&summary.feature[..FEATURE_DIM]);
            let feature = read_latent(&dir.join(id)).unwrap_or(feature);
            models.push(ModelEntry {
                model_id: id.to_string(),
                class: class.to_string(),
                variant: cat.unwrap_or_default().to_string(),
                extents: (Vec3::from(summary.max) - Vec3::from(summary.min)).into(),
                feature,
                file: format!("{id}/raw_model.obj"),
            });
            meshes.push(MeshSlot::lazy(dir.join(id).join("raw_model.obj")));
        }
        if let Err(e) = cache.save() {
            warnings.push(e);
        }
        Ok((Self::from_slots(format!("3D-FUTURE {}", dir.display()), models, meshes), warnings))
    }

    /// Models of a class.
    pub fn class_models(&self, class: &str) -> &[usize] {
        self.by_class.get(class).map(|v| v.as_slice()).unwrap_or(&[])
    }

    /// Index of the model with id `model_id`, `None` when the library has none.
    pub fn find(&self, model_id: &str) -> Option<usize> {
        self.models.iter().position(|m| m.model_id == model_id)
    }

    /// The best model of `class` for a feature and a box of full extents `size`;
    /// `None` when the library has no model of the class (callers fall back to a box).
    pub fn retrieve(
        &self,
        class: &str,
        feature: &[f32; FEATURE_DIM],
        size: [f32; 3],
        mode: RetrievalMode,
    ) -> Option<usize> {
        let fd = |m: &ModelEntry| m.feature.iter().zip(feature).map(|(a, b)| (a - b) * (a - b)).sum::<f32>().sqrt();
        let sd = |m: &ModelEntry| {
            // Compare proportions (the model is scaled to the box anyway).
            let norm = |e: [f32; 3]| {
                let s = e.iter().cloned().fold(1e-6, f32::max);
                [e[0] / s, e[1] / s, e[2] / s]
            };
            let (a, b) = (norm(m.extents), norm(size));
            (0..3).map(|k| (a[k].max(1e-3).ln() - b[k].max(1e-3).ln()).powi(2)).sum::<f32>().sqrt()
        };
        self.class_models(class).iter().copied().min_by(|&a, &b| {
            let score = |i: usize| {
                let m = &self.models[i];
                match mode {
                    RetrievalMode::Feature => fd(m),
                    RetrievalMode::Size => sd(m),
                    RetrievalMode::FeatureAndSize => fd(m) + sd(m),
                }
            };
            score(a).total_cmp(&score(b)).then(a.cmp(&b))
        })
    }
}

fn hierrel_scene_category(room: RoomType, category: &str) -> Option<&'static str> {
    hierrel_data::future::category_to_class(room, category)
}

/// A 3D-FUTURE model's `raw_model.obj` as a mesh; one without faces is an error.
fn read_model_obj(obj: &Path) -> Result<TriMesh, String> {
    let mesh = read_obj(obj)?;
    if mesh.indices.is_empty() {
        return Err(format!("{}: no faces", obj.display()));
    }
    Ok(mesh)
}

/// The plain material a 3D-FUTURE model is exported with (its textures are not read).
fn future_material(id: &str) -> Material {
    Material { name: format!("{id}-material"), base_color: [0.7, 0.7, 0.7, 1.0], metallic: 0.0, roughness: 0.8 }
}

/// DiffuScene's 32-d latent next to a model, if present and readable.
fn read_latent(model_dir: &Path) -> Option<[f32; FEATURE_DIM]> {
    hierrel_data::future::read_latent32(model_dir).ok().flatten()
}

/// Reads an OBJ's `v` and `f` lines (faces fanned into triangles; `v/vt/vn` and
/// negative indices understood; `mtllib` — even naming a missing file — and the rest
/// ignored). Takes what real 3D-FUTURE files hold: runs of spaces or tabs between
/// fields, `1e-05`-style numbers, LF, CRLF or CR line ends, comments, a byte-order
/// mark. Normals are flat.
pub fn read_obj(path: &Path) -> Result<TriMesh, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    parse_obj(&String::from_utf8_lossy(&bytes), path)
}

/// [`read_obj`] on text already read; `path` names it in errors.
pub fn parse_obj(text: &str, path: &Path) -> Result<TriMesh, String> {
    let mut verts: Vec<Vec3> = Vec::new();
    let mut mesh = TriMesh::default();
    for (ln, line) in hierrel_data::future::obj_lines(text) {
        let mut it = line.split_whitespace();
        match it.next() {
            Some("v") => {
                let Some(Ok(c)) = hierrel_data::future::obj_vertex(line) else {
                    return Err(format!("{}: line {ln}: expected 'v x y z' with finite numbers", path.display()));
                };
                let c = c.map(|x| x as f32);
                if c.iter().any(|x| !x.is_finite()) {
                    return Err(format!("{}: line {ln}: vertex {c:?} outside the f32 range", path.display()));
                }
                verts.push(Vec3::new(c[0], c[1], c[2]));
            }
            Some("f") => {
                let mut ids = Vec::new();
                for t in it {
                    let first = t.split('/').next().unwrap_or("");
                    let i: i64 =
                        first.parse().map_err(|_| format!("{}: line {ln}: bad face index '{t}'", path.display()))?;
                    let idx = if i < 0 { verts.len() as i64 + i } else { i - 1 };
                    if idx < 0 || idx as usize >= verts.len() {
                        return Err(format!(
                            "{}: line {ln}: face index {i} outside 1..={}",
                            path.display(),
                            verts.len()
                        ));
                    }
                    ids.push(idx as usize);
                }
                for k in 1..ids.len().saturating_sub(1) {
                    mesh.tri(verts[ids[0]], verts[ids[k]], verts[ids[k + 1]]);
                }
            }
            _ => {}
        }
    }
    Ok(mesh)
}
