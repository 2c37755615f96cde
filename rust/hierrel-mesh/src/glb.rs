//! Writing and reading binary glTF 2.0 (`.glb`).
//!
//! The writer emits one buffer, positions / normals / `u32` indices per primitive,
//! PBR metallic-roughness materials (alpha blending when alpha < 1), and nodes with
//! translation / rotation / scale, names and `extras`. The reader (the `gltf` crate)
//! returns every mesh's primitives with their materials, node transforms ignored:
//! library models are stored at the origin.

use crate::shapes::TriMesh;
use serde_json::{json, Value};

/// A PBR material.
#[derive(Debug, Clone, PartialEq)]
pub struct Material {
    /// Material name; the room exporter shares one glTF material per name.
    pub name: String,
    /// Base colour factor, linear RGBA in [0, 1]; alpha below 1 is written with alpha blending.
    pub base_color: [f32; 4],
    /// Metallic factor in [0, 1] (0 dielectric, 1 metal).
    pub metallic: f32,
    /// Perceptual roughness factor in [0, 1] (0 mirror-smooth, 1 fully rough).
    pub roughness: f32,
}

/// One node of the scene graph; `Node::default()` is an unnamed grouping node with the
/// identity transform.
#[derive(Debug, Clone)]
pub struct Node {
    /// Node name written to the glTF.
    pub name: String,
    /// Mesh index from [`GlbBuilder::add_mesh`]; `None` for a pure grouping node.
    pub mesh: Option<usize>,
    /// Translation in the parent's frame, metres.
    pub translation: [f32; 3],
    /// Unit quaternion `[x, y, z, w]` (`Default`: the identity `[0, 0, 0, 1]`).
    pub rotation: [f32; 4],
    /// Per-axis scale factors (`Default`: `[1, 1, 1]`).
    pub scale: [f32; 3],
    /// Child node indices from [`GlbBuilder::add_node`]; add children before their parent.
    pub children: Vec<usize>,
    /// JSON written as the node's glTF `extras`; `None` writes none.
    pub extras: Option<Value>,
}

impl Default for Node {
    fn default() -> Self {
        Node {
            name: String::new(),
            mesh: None,
            translation: [0.0; 3],
            rotation: [0.0, 0.0, 0.0, 1.0],
            scale: [1.0; 3],
            children: Vec::new(),
            extras: None,
        }
    }
}

/// Builds a `.glb` in memory.
#[derive(Debug, Default)]
pub struct GlbBuilder {
    bin: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
    meshes: Vec<Value>,
    materials: Vec<Value>,
    nodes: Vec<Value>,
}

impl GlbBuilder {
    /// An empty builder: no buffer data, meshes, materials or nodes.
    pub fn new() -> Self {
        Self::default()
    }

    fn view(&mut self, bytes: &[u8], target: u32) -> usize {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        let offset = self.bin.len();
        self.bin.extend_from_slice(bytes);
        self.views.push(json!({"buffer": 0, "byteOffset": offset, "byteLength": bytes.len(), "target": target}));
        self.views.len() - 1
    }

    fn accessor(
        &mut self,
        view: usize,
        component: u32,
        count: usize,
        kind: &str,
        min_max: Option<([f32; 3], [f32; 3])>,
    ) -> usize {
        let mut a = json!({"bufferView": view, "componentType": component, "count": count, "type": kind});
        if let Some((lo, hi)) = min_max {
            a["min"] = json!(lo);
            a["max"] = json!(hi);
        }
        self.accessors.push(a);
        self.accessors.len() - 1
    }

    /// Adds a double-sided PBR material and returns its index for [`GlbBuilder::add_mesh`].
    pub fn add_material(&mut self, m: &Material) -> usize {
        let mut v = json!({
            "name": m.name,
            "pbrMetallicRoughness": {"baseColorFactor": m.base_color, "metallicFactor": m.metallic, "roughnessFactor": m.roughness},
            "doubleSided": true,
        });
        if m.base_color[3] < 1.0 {
            v["alphaMode"] = json!("BLEND");
        }
        self.materials.push(v);
        self.materials.len() - 1
    }

    /// Adds a mesh of one primitive per `(triangles, material index)`; empty
    /// primitives are skipped. Returns the mesh index.
    pub fn add_mesh(&mut self, name: &str, prims: &[(TriMesh, usize)]) -> usize {
        let mut out = Vec::new();
        for (m, mat) in prims.iter().filter(|(m, _)| !m.indices.is_empty()) {
            let (lo, hi) = m.bounds().unwrap_or_default();
            let pos: Vec<u8> = m.positions.iter().flatten().flat_map(|f| f.to_le_bytes()).collect();
            let nrm: Vec<u8> = m.normals.iter().flatten().flat_map(|f| f.to_le_bytes()).collect();
            let idx: Vec<u8> = m.indices.iter().flat_map(|i| i.to_le_bytes()).collect();
            let (pv, nv, iv) = (self.view(&pos, 34962), self.view(&nrm, 34962), self.view(&idx, 34963));
            let pa = self.accessor(pv, 5126, m.positions.len(), "VEC3", Some((lo.into(), hi.into())));
            let na = self.accessor(nv, 5126, m.normals.len(), "VEC3", None);
            let ia = self.accessor(iv, 5125, m.indices.len(), "SCALAR", None);
            out.push(json!({"attributes": {"POSITION": pa, "NORMAL": na}, "indices": ia, "material": mat, "mode": 4}));
        }
        self.meshes.push(json!({"name": name, "primitives": out}));
        self.meshes.len() - 1
    }

    /// Adds a node and returns its index, for a parent's `children` or the roots of
    /// [`GlbBuilder::finish`].
    pub fn add_node(&mut self, n: &Node) -> usize {
        let mut v = json!({"name": n.name, "translation": n.translation, "rotation": n.rotation, "scale": n.scale});
        if let Some(m) = n.mesh {
            v["mesh"] = json!(m);
        }
        if !n.children.is_empty() {
            v["children"] = json!(n.children);
        }
        if let Some(e) = &n.extras {
            v["extras"] = e.clone();
        }
        self.nodes.push(v);
        self.nodes.len() - 1
    }

    /// The `.glb` bytes with `roots` as the scene's nodes.
    pub fn finish(mut self, roots: &[usize]) -> Vec<u8> {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        let doc = json!({
            "asset": {"version": "2.0", "generator": concat!("hierrel ", env!("CARGO_PKG_VERSION"))},
            "scene": 0,
            "scenes": [{"nodes": roots}],
            "nodes": self.nodes,
            "meshes": self.meshes,
            "materials": self.materials,
            "accessors": self.accessors,
            "bufferViews": self.views,
            "buffers": [{"byteLength": self.bin.len()}],
        });
        let mut text = serde_json::to_vec(&doc).unwrap_or_default();
        while !text.len().is_multiple_of(4) {
            text.push(b' ');
        }
        let total = 12 + 8 + text.len() + 8 + self.bin.len();
        let mut out = Vec::with_capacity(total);
        out.extend(b"glTF");
        out.extend(2u32.to_le_bytes());
        out.extend((total as u32).to_le_bytes());
        out.extend((text.len() as u32).to_le_bytes());
        out.extend(b"JSON");
        out.extend(text);
        out.extend((self.bin.len() as u32).to_le_bytes());
        out.extend(b"BIN\0");
        out.extend(self.bin);
        out
    }
}

/// Reads every mesh primitive of a `.glb` with its material.
pub fn read_glb(bytes: &[u8]) -> Result<Vec<(TriMesh, Material)>, String> {
    let g = gltf::Gltf::from_slice(bytes).map_err(|e| format!("not a valid glTF binary: {e}"))?;
    let blob = g.blob.as_deref().ok_or("no binary chunk")?;
    let mut out = Vec::new();
    for mesh in g.meshes() {
        for p in mesh.primitives() {
            let reader = p.reader(|b| if b.index() == 0 { Some(blob) } else { None });
            let positions: Vec<[f32; 3]> = reader.read_positions().ok_or("a primitive without POSITION")?.collect();
            let normals: Vec<[f32; 3]> = match reader.read_normals() {
                Some(n) => n.collect(),
                None => vec![[0.0, 1.0, 0.0]; positions.len()],
            };
            let indices: Vec<u32> = match reader.read_indices() {
                Some(i) => i.into_u32().collect(),
                None => (0..positions.len() as u32).collect(),
            };
            if indices.iter().any(|i| *i as usize >= positions.len()) || normals.len() != positions.len() {
                return Err("indices or normals out of range of the positions".into());
            }
            let m = p.material();
            let pbr = m.pbr_metallic_roughness();
            let material = Material {
                name: m.name().unwrap_or("material").to_string(),
                base_color: pbr.base_color_factor(),
                metallic: pbr.metallic_factor(),
                roughness: pbr.roughness_factor(),
            };
            out.push((TriMesh { positions, normals, indices }, material));
        }
    }
    Ok(out)
}
