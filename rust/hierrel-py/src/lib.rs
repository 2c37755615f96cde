//! `hierrel._hierrel`: the Python bindings (pyo3 + maturin). The public API is the
//! `hierrel` package (`python/hierrel/__init__.py`), which re-exports these.
//!
//! Every Rust error becomes `hierrel.HierrelError` carrying the Rust message (which
//! names the file, room and field); bad arguments raise `ValueError`.

use hierrel_data::{atiss, front, synth};
use hierrel_mesh::{Library as RsLibrary, RetrievalMode};
use hierrel_relations::triplet::{Kind, Layout};
use hierrel_relations::{O2oMethod, RoomTriplets, TripletConfig};
use hierrel_scene::io as sio;
use hierrel_scene::{RoomType, Scene as RsScene};
use numpy::{PyArray1, PyArray2, PyArray3, PyArrayMethods, PyReadonlyArray1};
use pyo3::create_exception;
use pyo3::exceptions::{PyException, PyIndexError, PyValueError};
use pyo3::prelude::*;
use std::path::PathBuf;

create_exception!(
    _hierrel,
    HierrelError,
    PyException,
    "An error from the hierrel engine; the message names the file, room and field."
);

fn err(e: impl std::fmt::Display) -> PyErr {
    HierrelError::new_err(e.to_string())
}

fn room_type(s: &str) -> PyResult<RoomType> {
    s.parse::<RoomType>().map_err(PyValueError::new_err)
}

/// One room: its type, floor plan, doors and objects.
#[pyclass(module = "hierrel", name = "Scene")]
#[derive(Clone)]
pub struct Scene {
    inner: RsScene,
}

#[pymethods]
impl Scene {
    /// Parses a scene from its JSON text (format `hierrel.scene`).
    #[staticmethod]
    fn from_json(text: &str) -> PyResult<Self> {
        sio::scene_from_json(std::path::Path::new("<string>"), text).map(|inner| Scene { inner }).map_err(err)
    }

    /// The scene as JSON text (format `hierrel.scene`, version 1).
    fn to_json(&self) -> String {
        sio::scene_to_json(&self.inner)
    }

    /// Writes the scene to a JSON file (atomically).
    fn save(&self, path: PathBuf) -> PyResult<()> {
        sio::save_scene(&path, &self.inner).map_err(err)
    }

    /// The room's id, unique within its set and the stem of its files.
    #[getter]
    fn id(&self) -> String {
        self.inner.id.clone()
    }

    /// The room type: "bedroom", "livingroom" or "diningroom".
    #[getter]
    fn room_type(&self) -> &'static str {
        self.inner.room_type.name()
    }

    /// The data-set split, "train", "val" or "test"; None for a room in no split
    /// (a generated one).
    #[getter]
    fn split(&self) -> Option<&'static str> {
        self.inner.split.map(|s| match s {
            hierrel_scene::Split::Train => "train",
            hierrel_scene::Split::Val => "val",
            hierrel_scene::Split::Test => "test",
        })
    }

    /// Floor-to-ceiling height, metres.
    #[getter]
    fn ceiling_height(&self) -> f32 {
        self.inner.ceiling_height
    }

    /// Number of objects.
    fn __len__(&self) -> usize {
        self.inner.objects.len()
    }

    /// Object classes, in slot order.
    #[getter]
    fn classes(&self) -> Vec<String> {
        self.inner.objects.iter().map(|o| o.class.clone()).collect()
    }

    /// Model ids (None where unknown), in slot order.
    #[getter]
    fn model_ids(&self) -> Vec<Option<String>> {
        self.inner.objects.iter().map(|o| o.model_id.clone()).collect()
    }

    /// Object centroids (N, 3), y up, metres.
    #[getter]
    fn positions<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let rows: Vec<Vec<f32>> = self.inner.objects.iter().map(|o| o.position.to_vec()).collect();
        rows2(py, rows, 3)
    }

    /// Half-extents (N, 3), metres.
    #[getter]
    fn sizes<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        rows2(py, self.inner.objects.iter().map(|o| o.size.to_vec()).collect(), 3)
    }

    /// Yaw angles (N,), radians (ATISS convention).
    #[getter]
    fn yaws<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f32>> {
        PyArray1::from_vec(py, self.inner.objects.iter().map(|o| o.yaw).collect())
    }

    /// Shape features (N, 32).
    #[getter]
    fn features<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        rows2(py, self.inner.objects.iter().map(|o| o.feature.to_vec()).collect(), 32)
    }

    /// Floor polygons as a list of (V, 2) arrays of ground-plane (x, z).
    #[getter]
    fn floor<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyArray2<f32>>>> {
        self.inner.floor.polygons.iter().map(|p| rows2(py, p.iter().map(|v| v.to_vec()).collect(), 2)).collect()
    }

    /// Index pairs of colliding objects (ground-plane overlap and vertical overlap).
    fn collisions(&self) -> Vec<(usize, usize)> {
        self.inner.collisions(1e-4)
    }

    /// Top-down render as an (H, W, 3) uint8 array: `style` "fid" (the FID
    /// protocol: 256², class colours, white, no floor) or "view" (floor, doors, legend).
    #[pyo3(signature = (style="fid", size=None))]
    fn render<'py>(&self, py: Python<'py>, style: &str, size: Option<u32>) -> PyResult<Bound<'py, PyArray3<u8>>> {
        use hierrel_scene::render;
        if let Some(s) = size {
            render::check_image_size(s).map_err(PyValueError::new_err)?;
        }
        let img = match style {
            "fid" => render::render_fid(&self.inner, size.unwrap_or(256)),
            "view" => render::render_view(
                &self.inner,
                &render::ViewOptions { size: size.unwrap_or(512), ..Default::default() },
            ),
            other => return Err(PyValueError::new_err(format!("style: expected 'fid' or 'view', found '{other}'"))),
        };
        let (w, h) = (img.width() as usize, img.height() as usize);
        let arr = PyArray1::from_vec(py, img.into_raw());
        arr.reshape([h, w, 3])
    }

    fn __repr__(&self) -> String {
        format!(
            "Scene(id={:?}, room_type={:?}, objects={})",
            self.inner.id,
            self.inner.room_type.name(),
            self.inner.objects.len()
        )
    }
}

/// Rows of `cols` values each as an (N, cols) array; an error when the values do not
/// fill N × cols (never expected: every caller passes fixed-length rows).
fn rows2(py: Python<'_>, rows: Vec<Vec<f32>>, cols: usize) -> PyResult<Bound<'_, PyArray2<f32>>> {
    let n = rows.len();
    let flat: Vec<f32> = rows.into_iter().flatten().collect();
    PyArray1::from_vec(py, flat).reshape([n, cols])
}

fn wrap(scenes: Vec<RsScene>) -> Vec<Scene> {
    scenes.into_iter().map(|inner| Scene { inner }).collect()
}

/// Loads rooms from a scene file, a scene-set file or a folder.
#[pyfunction]
fn load_scenes(path: PathBuf) -> PyResult<Vec<Scene>> {
    sio::load_scenes(&path).map(wrap).map_err(err)
}

/// The settle step of generation on one room: the smallest translations (and
/// near-axis angle snaps) that remove its collisions (the Col_obj rule), keep every
/// footprint on the floor (`keep_on_floor`) and door clearances free, after turning
/// near-axis yaws square (`square_up`) where that adds no conflict. `fixed[i]`
/// objects never move. Returns the settled room and the report (`moved_m` per
/// object, `mean_moved_m`, `max_moved_m`, `snapped`, `iterations`, and the
/// conflicts left: `collisions_left`, `outside_left`, `door_left`).
#[pyfunction]
#[pyo3(signature = (scene, fixed=None, keep_on_floor=true, max_iterations=40, square_up=false))]
fn settle<'py>(
    py: Python<'py>,
    scene: PyRef<'_, Scene>,
    fixed: Option<Vec<bool>>,
    keep_on_floor: bool,
    max_iterations: usize,
    square_up: bool,
) -> PyResult<(Scene, Bound<'py, pyo3::types::PyDict>)> {
    use hierrel_scene::settle::{settle as run, SettleOptions};
    if max_iterations > 1000 {
        return Err(PyValueError::new_err(format!("max_iterations: expected at most 1000, found {max_iterations}")));
    }
    let mut s = scene.inner.clone();
    s.validate().map_err(err)?;
    let fixed = fixed.unwrap_or_default();
    if fixed.len() > s.objects.len() {
        return Err(PyValueError::new_err(format!(
            "fixed: expected at most {} flags (one per object), found {}",
            s.objects.len(),
            fixed.len()
        )));
    }
    let r =
        run(&mut s, &fixed, &SettleOptions { keep_on_floor, max_iterations, square_up, ..SettleOptions::default() });
    let d = pyo3::types::PyDict::new(py);
    d.set_item("moved_m", r.moved_m.clone())?;
    d.set_item("mean_moved_m", r.mean_moved_m)?;
    d.set_item("max_moved_m", r.max_moved_m)?;
    d.set_item("snapped", r.snapped.clone())?;
    d.set_item("iterations", r.iterations)?;
    d.set_item("collisions_left", r.collisions_left)?;
    d.set_item("outside_left", r.outside_left)?;
    d.set_item("door_left", r.door_left)?;
    d.set_item("resolved", r.resolved())?;
    Ok((Scene { inner: s }, d))
}

/// Writes rooms as one scene-set file: `path` itself when it ends in `.json`, else
/// the data-set folder `path` (its `scenes.json`). The rooms must be of one type and
/// have ids of their own.
#[pyfunction]
fn save_scenes(path: PathBuf, scenes: Vec<PyRef<'_, Scene>>) -> PyResult<()> {
    let Some(first) = scenes.first() else { return Err(PyValueError::new_err("scenes: expected at least one room")) };
    if let Some((i, s)) = scenes.iter().enumerate().find(|(_, s)| s.inner.room_type != first.inner.room_type) {
        return Err(PyValueError::new_err(format!(
            "scenes[{i}]: room '{}' is a {}, expected {} like scenes[0] (one set holds one room type)",
            s.inner.id, s.inner.room_type, first.inner.room_type
        )));
    }
    let file = if path.extension().is_some_and(|e| e.eq_ignore_ascii_case("json")) {
        path
    } else {
        path.join(sio::SCENE_SET_FILE)
    };
    let set = hierrel_scene::SceneSet {
        room_type: first.inner.room_type,
        feature_source: first.inner.feature_source.clone(),
        provenance: "python".into(),
        scenes: scenes.iter().map(|s| s.inner.clone()).collect(),
    };
    sio::save_scene_set(&file, &set).map_err(err)
}

/// Generates procedural rooms (the stand-in for 3D-FRONT), deterministic by seed.
/// `features`: "library" (the procedural mesh library's variants) or "zero".
#[pyfunction]
#[pyo3(signature = (room, count, seed=0, test_fraction=0.2, features="library"))]
fn synthesize(room: &str, count: usize, seed: u64, test_fraction: f64, features: &str) -> PyResult<Vec<Scene>> {
    let room = room_type(room)?;
    if !(0.0..=1.0).contains(&test_fraction) {
        return Err(PyValueError::new_err(format!("test_fraction: expected a share in [0, 1], found {test_fraction}")));
    }
    let library = match features {
        "library" => true,
        "zero" => false,
        other => return Err(PyValueError::new_err(format!("features: expected 'library' or 'zero', found '{other}'"))),
    };
    let source = hierrel_data::DataSource::generator(synth::SynthConfig { room, count, seed, test_fraction }, library);
    Ok(wrap(source.load().map_err(err)?.scenes))
}

/// Imports 3D-FRONT scenes with their 3D-FUTURE models; returns the rooms and a
/// report dict (files, rooms_seen, rejected, bad_files, objects_skipped).
#[pyfunction]
fn import_front(
    py: Python<'_>,
    scenes_dir: PathBuf,
    future_dir: PathBuf,
    room: &str,
) -> PyResult<(Vec<Scene>, Py<PyAny>)> {
    let (set, r) = front::import(&scenes_dir, &future_dir, room_type(room)?).map_err(err)?;
    let report = pyo3::types::PyDict::new(py);
    report.set_item("files", r.files)?;
    report.set_item("rooms_seen", r.rooms_seen)?;
    report.set_item("rejected", r.rejected.iter().map(|x| (x.room.clone(), x.reason.clone())).collect::<Vec<_>>())?;
    report.set_item(
        "bad_files",
        r.bad_files.iter().map(|(p, e)| (p.display().to_string(), e.clone())).collect::<Vec<_>>(),
    )?;
    report.set_item("objects_skipped", r.objects_skipped)?;
    Ok((wrap(set.scenes), report.into_any().unbind()))
}

/// Reads an ATISS/DiffuScene preprocessed folder; returns rooms and the messages of
/// the rooms skipped.
#[pyfunction]
fn import_atiss(dir: PathBuf, room: &str) -> PyResult<(Vec<Scene>, Vec<String>)> {
    let (set, errors) = atiss::import(&dir, room_type(room)?).map_err(err)?;
    Ok((wrap(set.scenes), errors.iter().map(|e| e.to_string()).collect()))
}

/// Writes rooms in the ATISS/DiffuScene layout (boxes.npz + dataset_stats.txt).
#[pyfunction]
fn export_atiss(scenes: Vec<PyRef<'_, Scene>>, out: PathBuf) -> PyResult<usize> {
    let Some(first) = scenes.first() else { return Err(PyValueError::new_err("scenes: expected at least one room")) };
    let set = hierrel_scene::SceneSet {
        room_type: first.inner.room_type,
        feature_source: first.inner.feature_source.clone(),
        provenance: String::new(),
        scenes: scenes.iter().map(|s| s.inner.clone()).collect(),
    };
    atiss::export(&set, &out).map_err(err)
}

/// The hierarchical relationship triplets of one room.
#[pyclass(module = "hierrel", name = "Triplets")]
pub struct Triplets {
    inner: RoomTriplets,
    layout: Layout,
}

#[pymethods]
impl Triplets {
    /// Regions as lists of object indices.
    #[getter]
    fn regions(&self) -> Vec<Vec<u16>> {
        self.inner.regions.iter().map(|r| r.members.clone()).collect()
    }

    /// The dominant object of each region.
    #[getter]
    fn dominants(&self) -> Vec<u16> {
        self.inner.regions.iter().map(|r| r.dominant).collect()
    }

    /// Objects in no region (DBSCAN noise).
    #[getter]
    fn noise(&self) -> Vec<u16> {
        self.inner.noise.clone()
    }

    /// Triangles of one kind ("o2r", "o2o" or "c2c") in the room's layout, as a
    /// (T, 3, 2) array of ground-plane (x, z).
    fn triangles<'py>(&self, py: Python<'py>, kind: &str) -> PyResult<Bound<'py, PyArray3<f64>>> {
        let k = parse_kind(kind)?;
        let tris: Vec<f64> = self
            .inner
            .of_kind(k)
            .flat_map(|t| self.layout.triangle(t, &self.inner.regions))
            .flat_map(|p| [p.x, p.y])
            .collect();
        let n = tris.len() / 6;
        PyArray1::from_vec(py, tris).reshape([n, 3, 2])
    }

    /// Number of triplets of a kind.
    fn count(&self, kind: &str) -> PyResult<usize> {
        Ok(self.inner.count(parse_kind(kind)?))
    }

    /// The triplets as JSON (vertex references, as cached in triplets.json).
    fn to_json(&self) -> String {
        serde_json::to_string(&self.inner).unwrap_or_default()
    }

    fn __repr__(&self) -> String {
        format!(
            "Triplets(regions={}, o2r={}, o2o={}, c2c={})",
            self.inner.regions.len(),
            self.inner.count(Kind::O2R),
            self.inner.count(Kind::O2O),
            self.inner.count(Kind::C2C)
        )
    }
}

fn parse_kind(kind: &str) -> PyResult<Kind> {
    match kind {
        "o2r" => Ok(Kind::O2R),
        "o2o" => Ok(Kind::O2O),
        "c2c" => Ok(Kind::C2C),
        other => Err(PyValueError::new_err(format!("kind: expected 'o2r', 'o2o' or 'c2c', found '{other}'"))),
    }
}

/// Extracts the triplets of a room (the paper's defaults).
#[pyfunction]
#[pyo3(signature = (scene, o2o="point-links", eps=1.8, min_samples=2, lambda_giou=0.02))]
fn extract_triplets(scene: &Scene, o2o: &str, eps: f64, min_samples: usize, lambda_giou: f64) -> PyResult<Triplets> {
    let o2o: O2oMethod = o2o.parse().map_err(PyValueError::new_err)?;
    let cfg = TripletConfig { o2o, eps, min_samples, lambda_giou, ..Default::default() };
    let inner = hierrel_relations::try_extract(&scene.inner, &cfg).map_err(PyValueError::new_err)?;
    Ok(Triplets { inner, layout: Layout::from_scene(&scene.inner) })
}

/// A furniture library: the procedural one, a library folder, or a 3D-FUTURE folder.
#[pyclass(module = "hierrel", name = "Library")]
pub struct Library {
    inner: RsLibrary,
    /// Messages about models that could not be loaded.
    #[pyo3(get)]
    warnings: Vec<String>,
}

#[pymethods]
impl Library {
    /// The procedural library (what `assets/library` holds), built in memory.
    #[staticmethod]
    fn procedural() -> Self {
        Library { inner: RsLibrary::procedural(), warnings: Vec::new() }
    }

    /// Opens a library folder with index.json; broken models are left out and
    /// listed in `warnings`.
    #[staticmethod]
    fn open(dir: PathBuf) -> PyResult<Self> {
        let (inner, warnings) = RsLibrary::open(&dir).map_err(err)?;
        Ok(Library { inner, warnings })
    }

    /// Opens a real 3D-FUTURE folder for a room type's classes.
    #[staticmethod]
    fn open_future(dir: PathBuf, room: &str) -> PyResult<Self> {
        let (inner, warnings) = RsLibrary::open_future(&dir, room_type(room)?).map_err(err)?;
        Ok(Library { inner, warnings })
    }

    /// The library's name (recorded in exported rooms).
    #[getter]
    fn name(&self) -> String {
        self.inner.name.clone()
    }

    /// Number of models that loaded.
    fn __len__(&self) -> usize {
        self.inner.models.len()
    }

    /// Model ids of a class.
    fn models(&self, class_name: &str) -> Vec<String> {
        self.inner.class_models(class_name).iter().map(|&i| self.inner.models[i].model_id.clone()).collect()
    }

    /// The 32-d feature of a model.
    fn feature<'py>(&self, py: Python<'py>, model_id: &str) -> PyResult<Bound<'py, PyArray1<f32>>> {
        let i = self
            .inner
            .find(model_id)
            .ok_or_else(|| PyIndexError::new_err(format!("no model '{model_id}' in {}", self.inner.name)))?;
        Ok(PyArray1::from_vec(py, self.inner.models[i].feature.to_vec()))
    }

    /// The best model id of `class_name` for a feature (32,) and full extents, by
    /// "feature", "size" or "feature-size"; None when the class has no model.
    #[pyo3(signature = (class_name, feature, size=(1.0, 1.0, 1.0), mode="feature"))]
    fn retrieve(
        &self,
        class_name: &str,
        feature: PyReadonlyArray1<'_, f32>,
        size: (f32, f32, f32),
        mode: &str,
    ) -> PyResult<Option<String>> {
        let mode: RetrievalMode = mode.parse().map_err(PyValueError::new_err)?;
        let f = feature.as_slice().map_err(|e| PyValueError::new_err(format!("feature: {e}")))?;
        if f.len() != 32 {
            return Err(PyValueError::new_err(format!("feature: expected 32 values, found {}", f.len())));
        }
        let mut a = [0.0f32; 32];
        a.copy_from_slice(f);
        Ok(self
            .inner
            .retrieve(class_name, &a, [size.0, size.1, size.2], mode)
            .map(|i| self.inner.models[i].model_id.clone()))
    }

    /// Writes `scene` as glTF 2.0 binary; returns the model id used per object (None
    /// for a fallback box) — warnings go to `warnings`.
    #[pyo3(signature = (scene, path, mode="feature"))]
    fn export_glb(&mut self, scene: &Scene, path: PathBuf, mode: &str) -> PyResult<Vec<Option<String>>> {
        let mode: RetrievalMode = mode.parse().map_err(PyValueError::new_err)?;
        let (bytes, report) = hierrel_mesh::export::export_glb(&scene.inner, &self.inner, mode);
        sio::atomic_write(&path, &bytes).map_err(err)?;
        self.warnings.extend(report.warnings);
        Ok(report.models)
    }
}

/// The geometric metrics of `generated` against `reference` (no images): a dict with
/// col_obj, col_scene, col_depth_median_m (how deep colliding pairs interpenetrate,
/// metres; None without collisions), r_out, ckl_x100, d_obj and the frequent pairs' expected
/// distances (definitions: docs/evaluation.md). Image metrics (FID, KID, SCA) need
/// libtorch and run in the worker: :func:`hierrel.evaluate`.
#[pyfunction]
fn geometric_metrics<'py>(
    py: Python<'py>,
    generated: Vec<PyRef<'_, Scene>>,
    reference: Vec<PyRef<'_, Scene>>,
) -> PyResult<Bound<'py, pyo3::types::PyDict>> {
    use hierrel_scene::metrics;
    let g: Vec<RsScene> = generated.iter().map(|s| s.inner.clone()).collect();
    let r: Vec<RsScene> = reference.iter().map(|s| s.inner.clone()).collect();
    let Some(room) = r.first().or(g.first()).map(|s| s.room_type) else {
        return Err(PyValueError::new_err("geometric_metrics: expected at least one scene"));
    };
    if let Some(s) = g.iter().chain(&r).find(|s| s.room_type != room) {
        return Err(err(format!("room '{}' is a {}, expected {room} like the first", s.id, s.room_type)));
    }
    let col = metrics::collisions(&g);
    let (r_out, _) = metrics::out_of_floor(&g);
    let (d_obj, pairs) = metrics::d_obj(&g, &r, room);
    let d = pyo3::types::PyDict::new(py);
    d.set_item("col_obj", col.col_obj)?;
    d.set_item("col_scene", col.col_scene)?;
    d.set_item("col_depth_median_m", metrics::quantile(&col.depths_m, 0.5))?;
    d.set_item("r_out", r_out)?;
    d.set_item("doors_blocked", metrics::doors_blocked(&g))?;
    d.set_item("ckl_x100", metrics::ckl(&g, &r, room) * 100.0)?;
    d.set_item("d_obj", d_obj)?;
    let rows: Vec<(String, String, f64, f64)> =
        pairs.into_iter().map(|p| (p.pair.0, p.pair.1, p.expected_reference, p.expected_generated)).collect();
    d.set_item("pairs", rows)?;
    Ok(d)
}

/// Class names of a room type, in class-index order.
#[pyfunction]
fn classes(room: &str) -> PyResult<Vec<&'static str>> {
    Ok(room_type(room)?.classes().to_vec())
}

/// The file name stem of a room id: the one rule every writer of per-room files uses
/// (`hierrel generate`, `render`, `export`, the ATISS export), safe on every system
/// and different for different ids.
#[pyfunction]
fn file_stem(room_id: &str) -> String {
    hierrel_scene::io::file_stem(room_id)
}

#[pymodule]
fn _hierrel(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("HierrelError", m.py().get_type::<HierrelError>())?;
    m.add_class::<Scene>()?;
    m.add_class::<Triplets>()?;
    m.add_class::<Library>()?;
    m.add_function(wrap_pyfunction!(load_scenes, m)?)?;
    m.add_function(wrap_pyfunction!(settle, m)?)?;
    m.add_function(wrap_pyfunction!(save_scenes, m)?)?;
    m.add_function(wrap_pyfunction!(synthesize, m)?)?;
    m.add_function(wrap_pyfunction!(import_front, m)?)?;
    m.add_function(wrap_pyfunction!(import_atiss, m)?)?;
    m.add_function(wrap_pyfunction!(export_atiss, m)?)?;
    m.add_function(wrap_pyfunction!(extract_triplets, m)?)?;
    m.add_function(wrap_pyfunction!(classes, m)?)?;
    m.add_function(wrap_pyfunction!(file_stem, m)?)?;
    m.add_function(wrap_pyfunction!(geometric_metrics, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
