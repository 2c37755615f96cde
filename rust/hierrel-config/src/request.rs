//! The generation request: everything `hierrel generate` is asked to do, as one value.
//! The command's flags build it, `hierrel generate --request FILE.json` reads it (flags
//! given beside the file override its fields), and `hierrel schema request` writes its
//! JSON Schema (checked in as `docs/schema/request.schema.json`), so the Python package
//! and the Blender add-on send requests without retyping a default: the defaults live
//! here alone ([`GenerateRequest::default`]).

use crate::guidance::{GuidanceConfig, GuidanceMode};
use crate::ConfigError;
use hierrel_scene::{Door, FloorPlan, RoomType, Scene, SceneObject};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The `format` of a request file.
pub const REQUEST_FORMAT: &str = "hierrel.request";
/// The request version this build reads and writes.
pub const REQUEST_VERSION: u32 = 1;
/// Most rooms one request generates.
pub const MAX_COUNT: usize = 1_000_000;
/// Largest batch of rooms sampled together.
pub const MAX_BATCH: usize = 16_384;
/// Most DDIM steps (the longest schedule a model may have).
pub const MAX_STEPS: usize = crate::train::MAX_DIFFUSION_STEPS;

/// What is generated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum TaskKind {
    /// New rooms.
    #[default]
    Unconditional,
    /// Re-place the given `objects` (classes, sizes and features kept).
    Rearrange,
    /// Keep the given `objects` where they are and add the rest.
    Complete,
}

/// The denoising sampler.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum SamplerKind {
    /// DDIM over `steps` respaced steps with stochasticity `eta`.
    #[default]
    Ddim,
    /// Ancestral DDPM over every step of the model's schedule (the paper's).
    Ddpm,
}

/// One floor plan to generate in, with its doors (their clearance zones are kept free).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct FloorSpec {
    /// The floor plan to furnish (ground-plane polygons, metres).
    pub floor: FloorPlan,
    /// Its doors (absent: none).
    #[serde(default)]
    pub doors: Vec<Door>,
}

/// Changes to the model card's guidance and settle settings (absent fields keep the
/// card's, or [`GuidanceConfig::default`] for a card without them).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct GuidanceOverrides {
    /// none (raw samples), collision, floor (out-of-floor and doors; floor models) or all.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mode: Option<GuidanceMode>,
    /// Weight of the collision penalty (the penalties are all m²; 0 switches one off).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub collision_weight: Option<f64>,
    /// Weight of the out-of-floor penalty.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub floor_weight: Option<f64>,
    /// Weight of the door-clearance penalty.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub door_weight: Option<f64>,
    /// Guide the angles too (radians per m² per radian; 0: translations only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub angle_weight: Option<f64>,
    /// Guided steps at the end of sampling (card default: a fifth of the sampler's).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub last_steps: Option<usize>,
    /// Largest move per guided step along x and z, metres.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub clip_m: Option<f64>,
    /// Run the settle step after sampling (default: on unless mode is none).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub settle: Option<bool>,
    /// In the settle step, turn every near-axis yaw square where that adds no conflict.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub square_up: Option<bool>,
    /// The floor-support clamp of every step's `x̄0` (floor models; default on, raw
    /// sampling included): each footprint kept on the floor (an L's notch included).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub floor_clamp: Option<bool>,
    /// The wall snap of every step's `x̄0` (floor models with wall classes; default
    /// on, raw sampling included): wall pieces near a wall moved onto it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub wall_snap: Option<bool>,
    /// The door clamp of every step's `x̄0` (floor models, with the floor clamp;
    /// default off): pieces kept out of the doors' clearances where they fit beside them.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub door_clamp: Option<bool>,
    /// The axis snap (default 2°, raw sampling included; 0: off): yaws within this
    /// many degrees of a multiple of 90° turned square as the layout is decoded.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub axis_snap_degrees: Option<f64>,
}

impl GuidanceOverrides {
    /// These changes on top of `base`'s: a field set here wins.
    pub fn over(&self, base: &GuidanceOverrides) -> GuidanceOverrides {
        GuidanceOverrides {
            mode: self.mode.or(base.mode),
            collision_weight: self.collision_weight.or(base.collision_weight),
            floor_weight: self.floor_weight.or(base.floor_weight),
            door_weight: self.door_weight.or(base.door_weight),
            angle_weight: self.angle_weight.or(base.angle_weight),
            last_steps: self.last_steps.or(base.last_steps),
            clip_m: self.clip_m.or(base.clip_m),
            settle: self.settle.or(base.settle),
            square_up: self.square_up.or(base.square_up),
            floor_clamp: self.floor_clamp.or(base.floor_clamp),
            wall_snap: self.wall_snap.or(base.wall_snap),
            door_clamp: self.door_clamp.or(base.door_clamp),
            axis_snap_degrees: self.axis_snap_degrees.or(base.axis_snap_degrees),
        }
    }

    /// `base` (a card's settings, or the defaults) with these changes on top.
    pub fn apply(&self, base: Option<&GuidanceConfig>) -> GuidanceConfig {
        let mut g = base.cloned().unwrap_or_default();
        if let Some(m) = self.mode {
            g.mode = m;
        }
        for (dst, src) in [
            (&mut g.collision_weight, self.collision_weight),
            (&mut g.floor_weight, self.floor_weight),
            (&mut g.door_weight, self.door_weight),
            (&mut g.angle_weight, self.angle_weight),
        ] {
            if let Some(v) = src {
                *dst = v;
            }
        }
        if self.last_steps.is_some() {
            g.last_steps = self.last_steps;
        }
        if self.clip_m.is_some() {
            g.clip_m = self.clip_m;
        }
        if self.settle.is_some() {
            g.settle = self.settle;
        }
        if let Some(v) = self.square_up {
            g.settle_options.square_up = v;
        }
        if let Some(v) = self.floor_clamp {
            g.floor_clamp = v;
        }
        if let Some(v) = self.wall_snap {
            g.wall_snap = v;
        }
        if let Some(v) = self.door_clamp {
            g.door_clamp = v;
        }
        if let Some(v) = self.axis_snap_degrees {
            g.axis_snap_degrees = v;
        }
        g
    }
}

/// A generation request (`hierrel generate`; a request file is this as JSON).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct GenerateRequest {
    /// `hierrel.request`.
    pub format: String,
    /// The request version (this build: 1).
    pub version: u32,
    /// What is generated (default: new rooms).
    pub task: TaskKind,
    /// The room type (checked against the model's). Without `model`, it names the
    /// shipped model: `<room>-uncond`, or `<room>-floor` when floors are given.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub room: Option<RoomType>,
    /// A model folder (relative to the working directory) or the name of a shipped model.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub model: Option<String>,
    /// Rooms to generate.
    #[schemars(range(min = 1, max = MAX_COUNT))]
    pub count: usize,
    /// Room `i` of the request is the same for the same seed, whatever `batch`.
    pub seed: u64,
    /// The denoising sampler (default: DDIM; `steps` and `eta` are DDIM's).
    pub sampler: SamplerKind,
    /// DDIM steps.
    #[schemars(range(min = 1, max = MAX_STEPS))]
    pub steps: usize,
    /// DDIM η: 0 deterministic, 1 ancestral on the respaced schedule.
    #[schemars(range(min = 0.0, max = 1.0))]
    pub eta: f64,
    /// Rooms sampled together (speed and memory only: the rooms do not depend on it).
    #[schemars(range(min = 1, max = MAX_BATCH))]
    pub batch: usize,
    /// Changes to the model card's guidance and settle settings (default: none).
    pub guidance: GuidanceOverrides,
    /// Floor plans (floor-conditioned models need them, unconditional ones refuse
    /// them): room `i` is generated in `floors[i % floors.len()]`.
    pub floors: Vec<FloorSpec>,
    /// The given objects of `rearrange` and `complete`.
    pub objects: Vec<SceneObject>,
    /// Output folder (relative to the working directory): one `<id>.json` (and
    /// `<id>.png`) per room, `sheet.png`, `settle.json`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub out: Option<PathBuf>,
    /// Render a PNG per room and a contact sheet.
    pub render: bool,
    /// Replace the rooms an earlier run left in `out` (else such a folder is refused).
    pub overwrite: bool,
}

impl Default for GenerateRequest {
    fn default() -> Self {
        Self {
            format: REQUEST_FORMAT.into(),
            version: REQUEST_VERSION,
            task: TaskKind::Unconditional,
            room: None,
            model: None,
            count: 1,
            seed: 0,
            sampler: SamplerKind::Ddim,
            steps: 50,
            eta: 1.0,
            batch: 64,
            guidance: GuidanceOverrides::default(),
            floors: Vec::new(),
            objects: Vec::new(),
            out: None,
            render: true,
            overwrite: false,
        }
    }
}

impl GenerateRequest {
    /// Parses and checks request JSON; errors name the file and the field.
    pub fn from_json(path: &Path, text: &str) -> Result<Self, ConfigError> {
        crate::parse_json::<GenerateRequest>(path, text)?.checked(path)
    }

    /// [`Self::from_json`] for a request already parsed as JSON (a `hierrel serve`
    /// message); `path` names it in errors.
    pub fn from_value(path: &Path, v: serde_json::Value) -> Result<Self, ConfigError> {
        crate::from_json_value::<GenerateRequest>(path, v)?.checked(path)
    }

    /// The request if its format, version and numbers are valid.
    fn checked(self, path: &Path) -> Result<Self, ConfigError> {
        let req = self;
        if req.format != REQUEST_FORMAT || req.version != REQUEST_VERSION {
            return Err(ConfigError::file(
                path,
                format!(
                    "field 'format'/'version': expected {REQUEST_FORMAT} version {REQUEST_VERSION}, found {} version {}",
                    req.format, req.version
                ),
            ));
        }
        req.validate().map_err(|m| ConfigError::file(path, m))?;
        Ok(req)
    }

    /// Reads and checks the request file `path`.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let text = crate::read_text(path)?;
        Self::from_json(path, &text)
    }

    /// The request as JSON text.
    pub fn to_json(&self) -> String {
        // Plain data with string keys: serialising it cannot fail.
        serde_json::to_string_pretty(self).unwrap_or_default()
    }

    /// The model it names: `model`, else the shipped model of `room` (`<room>-floor`
    /// when floors are given, else `<room>-uncond`).
    pub fn model_name(&self) -> Result<String, String> {
        match (&self.model, self.room) {
            (Some(m), _) => Ok(m.clone()),
            (None, Some(r)) => Ok(format!("{r}-{}", if self.floors.is_empty() { "uncond" } else { "floor" })),
            (None, None) => Err("model or room: expected at least one".into()),
        }
    }

    /// Every number and every given object or floor, checked before a model is loaded:
    /// the field and what was expected. What depends on the model (its room type,
    /// whether it needs a floor, its schedule) is checked when it is loaded.
    pub fn validate(&self) -> Result<(), String> {
        if !(1..=MAX_COUNT).contains(&self.count) {
            return Err(format!("count: expected 1 to {MAX_COUNT} rooms, found {}", self.count));
        }
        if !(1..=MAX_BATCH).contains(&self.batch) {
            return Err(format!("batch: expected 1 to {MAX_BATCH} rooms sampled together, found {}", self.batch));
        }
        if self.sampler == SamplerKind::Ddim {
            if !(1..=MAX_STEPS).contains(&self.steps) {
                return Err(format!("steps: expected 1 to {MAX_STEPS} DDIM steps, found {}", self.steps));
            }
            if !(0.0..=1.0).contains(&self.eta) {
                return Err(format!("eta: expected 0 ≤ η ≤ 1 (0 deterministic, 1 ancestral), found {}", self.eta));
            }
        }
        match (self.task, self.objects.is_empty()) {
            (TaskKind::Unconditional, false) => {
                return Err(format!(
                    "objects: an unconditional request takes no given objects (found {}; task 'rearrange' or 'complete' uses them)",
                    self.objects.len()
                ))
            }
            (TaskKind::Rearrange | TaskKind::Complete, true) => {
                return Err(format!("objects: task '{}' needs at least one given object", self.task_name()))
            }
            _ => {}
        }
        for (i, o) in self.objects.iter().enumerate() {
            if let Some(room) = self.room {
                if room.class_index(&o.class).is_none() {
                    return Err(format!(
                        "objects[{i}].class: expected one of the {room} classes ({}), found '{}'",
                        room.classes().join(", "),
                        o.class
                    ));
                }
            }
            hierrel_scene::scene::check_object(o)
                .map_err(|(field, expected)| format!("objects[{i}].{field}: expected {expected}"))?;
        }
        for (i, f) in self.floors.iter().enumerate() {
            let probe = Scene {
                id: "request".into(),
                room_type: self.room.unwrap_or(RoomType::Bedroom),
                floor: f.floor.clone(),
                doors: f.doors.clone(),
                ceiling_height: hierrel_scene::DEFAULT_CEILING_M,
                objects: Vec::new(),
                feature_source: Default::default(),
                split: None,
            };
            probe.validate().map_err(|e| format!("floors[{i}].{}: expected {}", e.field, e.expected))?;
        }
        let g = self.guidance.apply(None);
        let steps = if self.sampler == SamplerKind::Ddim { self.steps } else { MAX_STEPS };
        g.validate(steps, true)?;
        if let Some(m) = &self.model {
            if m.trim().is_empty() {
                return Err("model: expected a model folder or a shipped model's name, found ''".into());
            }
        }
        Ok(())
    }

    fn task_name(&self) -> &'static str {
        match self.task {
            TaskKind::Unconditional => "unconditional",
            TaskKind::Rearrange => "rearrange",
            TaskKind::Complete => "complete",
        }
    }
}

/// The JSON Schema of [`GenerateRequest`] (what `hierrel schema request` prints).
pub fn request_schema() -> String {
    let schema = schemars::schema_for!(GenerateRequest);
    // A schema is plain JSON values: serialising it cannot fail.
    serde_json::to_string_pretty(&schema).unwrap_or_default() + "\n"
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<GenerateRequest, String> {
        GenerateRequest::from_json(Path::new("req.json"), text).map_err(|e| e.to_string())
    }

    #[test]
    fn an_empty_object_is_the_default_request() {
        let r = parse(r#"{"room": "bedroom"}"#).expect("valid");
        assert_eq!(r, GenerateRequest { room: Some(RoomType::Bedroom), ..Default::default() });
        assert_eq!(r.model_name().expect("name"), "bedroom-uncond");
        let back = parse(&r.to_json()).expect("round trip");
        assert_eq!(back, r);
    }

    #[test]
    fn bad_requests_name_the_file_and_field() {
        for (text, want) in [
            (r#"{"count": 0}"#, "count"),
            (r#"{"steps": 0}"#, "steps"),
            (r#"{"eta": 2.0}"#, "eta"),
            (r#"{"batch": 100000}"#, "batch"),
            (r#"{"sampler": "euler"}"#, "field 'sampler'"),
            (r#"{"colour": 1}"#, "colour"),
            (r#"{"version": 9}"#, "'format'/'version'"),
            (r#"{"task": "complete"}"#, "objects: task 'complete'"),
            (r#"{"guidance": {"clip_m": -1}}"#, "guidance.clip_m"),
            (r#"{"guidance": {"last_steps": 60}}"#, "guidance.last_steps"),
            (r#"{"floors": [{"floor": {"polygons": [[[0,0],[1,0]]]}}]}"#, "floors[0].floor.polygons[0]"),
            (
                r#"{"room": "bedroom", "task": "rearrange", "objects": [{"class": "piano", "size": [1,1,1], "position": [0,1,0], "yaw": 0}]}"#,
                "objects[0].class",
            ),
            (
                r#"{"task": "rearrange", "objects": [{"class": "bed", "size": [1e9,1,1], "position": [0,1,0], "yaw": 0}]}"#,
                "objects[0].size",
            ),
        ] {
            let e = parse(text).expect_err(text);
            assert!(e.contains("req.json") && e.contains(want), "{text}: {e}");
        }
        assert!(GenerateRequest::default().model_name().is_err());
    }

    #[test]
    fn overrides_change_only_what_they_name() {
        let card = GuidanceConfig { collision_weight: 3.0, ..GuidanceConfig::default() };
        let o = GuidanceOverrides { mode: Some(GuidanceMode::Collision), clip_m: Some(0.1), ..Default::default() };
        let g = o.apply(Some(&card));
        assert_eq!((g.mode, g.collision_weight, g.clip_m), (GuidanceMode::Collision, 3.0, Some(0.1)));
        assert_eq!(GuidanceOverrides::default().apply(Some(&card)), card);
        let top = GuidanceOverrides { clip_m: Some(0.3), settle: Some(false), ..Default::default() };
        let both = top.over(&o);
        assert_eq!((both.mode, both.clip_m, both.settle), (Some(GuidanceMode::Collision), Some(0.3), Some(false)));
        // The door clamp: off unless asked for, never without the floor clamp.
        assert!(!GuidanceConfig::default().clamps_doors() && !GuidanceConfig::none().clamps_doors());
        let raw_doors =
            GuidanceOverrides { door_clamp: Some(true), ..Default::default() }.apply(Some(&GuidanceConfig::none()));
        assert!(raw_doors.clamps_doors());
        assert!(!GuidanceConfig { floor_clamp: false, ..raw_doors }.clamps_doors());
        let off = GuidanceOverrides { door_clamp: Some(false), ..Default::default() }.apply(None);
        assert!(!off.clamps_doors());
        // The axis snap: 2° unless asked otherwise, raw sampling included; checked.
        assert_eq!(GuidanceConfig::none().axis_snap_degrees, 2.0);
        let square = GuidanceOverrides { axis_snap_degrees: Some(0.0), ..Default::default() };
        assert_eq!(square.apply(Some(&GuidanceConfig::none())).axis_snap_degrees, 0.0);
        for bad in [-1.0, 11.0, f64::NAN] {
            let g = GuidanceOverrides { axis_snap_degrees: Some(bad), ..Default::default() }.apply(None);
            let e = g.validate(50, false).expect_err("bad axis snap");
            assert!(e.contains("guidance.axis_snap_degrees") && e.contains("0 (off) to 10"), "{e}");
        }
    }

    #[test]
    fn the_schema_names_every_field_with_its_default() {
        let s: serde_json::Value = serde_json::from_str(&request_schema()).expect("JSON");
        let props = s["properties"].as_object().expect("properties");
        for f in ["task", "room", "model", "count", "seed", "sampler", "steps", "eta", "guidance", "floors", "objects"]
        {
            assert!(props.contains_key(f), "schema lacks {f}");
        }
        assert_eq!(props["steps"]["default"], 50);
        assert_eq!(props["eta"]["default"], 1.0);
    }
}
