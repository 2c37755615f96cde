//! Generation with a trained model: the four tasks of the paper (unconditional,
//! floor-conditioned, rearrangement, completion) as sampling with known values.
//!
//! * **Unconditional**: every slot from noise.
//! * **Floor-conditioned**: the same with the floor mask as context (the model must
//!   have been trained floor-conditioned); the floor becomes the room's floor.
//! * **Rearrangement**: the given objects' classes, sizes and features are known
//!   (and the remaining slots known empty); positions and angles are generated.
//! * **Completion**: the given objects are known completely; the other slots are
//!   generated (they may stay empty).
//!
//! Room `i` of a request is sampled from its own stream `room_seed(seed, i)`, so a room does not depend
//! on how many others are generated with it (to float precision: batched kernels
//! round differently, by well under a millimetre with guidance on).
//!
//! By default sampling is guided and followed by the settle step ([`crate::guidance`],
//! [`hierrel_scene::settle`]), so every room is physically valid whatever the network;
//! [`GuidanceConfig::none`] gives the raw samples. The decoding keeps two rules in raw
//! sampling too: the axis snap (yaws within 2° of a multiple of 90° turned square,
//! [`snap_to_axes`]) and, for a room without a floor plan, a floor centred on the
//! model's origin ([`centred_footprint_rectangle`]).

use crate::diffusion::{room_seed, Ddim, Ddpm, Sampler};
use crate::floor::{floor_mask, FloorEdges};
use crate::guidance::{
    floor_clamp_delta, guidance_delta, wall_gap_table, wall_snap_delta, GuidanceConfig, GuideGeometry,
};
use crate::model::{LayoutModel, ModelError};
use crate::pipeline::{sample_guided, Known, SampleSpec};
use hierrel_data::dataset::{canonical_order, SlotLayout};
use hierrel_scene::settle::{settle, SettleReport};
use hierrel_scene::{Door, FeatureSource, FloorPlan, Scene, SceneObject};
use tch::{Kind, Tensor};

/// Which sampler to run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SamplerChoice {
    /// Ancestral DDPM over every step (the paper's).
    Ddpm,
    /// DDIM over `steps` steps; `eta` 0 is deterministic, 1 is ancestral sampling on
    /// the respaced schedule.
    Ddim {
        /// Steps visited (at least 1; capped at the schedule's length).
        steps: usize,
        /// Stochasticity `η` in [0, 1].
        eta: f64,
    },
}

/// What to generate.
#[derive(Debug, Clone, PartialEq)]
pub enum Task {
    /// Every slot generated (from the floor plan alone for floor-conditioned models).
    Unconditional,
    /// Re-place these objects (classes, sizes, features kept).
    Rearrange(Vec<SceneObject>),
    /// Keep these objects and add the rest.
    Complete(Vec<SceneObject>),
}

/// A generation request.
#[derive(Debug, Clone)]
pub struct Request {
    /// Rooms to generate, 1 to [`MAX_COUNT`].
    pub count: usize,
    /// Base seed: room `i` is sampled from the stream `room_seed(seed, i)`.
    pub seed: u64,
    /// The reverse-process sampler (default DDIM-50 with `η` = 1).
    pub sampler: SamplerChoice,
    /// Floor plans (required by floor-conditioned models, refused by the others):
    /// room `i` gets `floors[i % floors.len()]`.
    pub floors: Vec<FloorPlan>,
    /// The doors of each floor plan (`doors[i % len]` for room `i`; may be empty):
    /// their clearance zones are kept free by guidance and the settle step, and the
    /// rooms carry them.
    pub doors: Vec<Vec<Door>>,
    /// What is known in advance: nothing, or the objects to re-place or complete.
    pub task: Task,
    /// Physical guidance during sampling and the settle step after it (on by default;
    /// [`GuidanceConfig::none`] gives the raw samples).
    pub guidance: GuidanceConfig,
    /// Rooms sampled together (memory/speed trade-off; results do not depend on it).
    pub batch: usize,
    /// Prefix of the room ids (`<prefix>_0000`, ...).
    pub id_prefix: String,
}

pub use hierrel_config::request::{MAX_BATCH, MAX_COUNT};

impl Request {
    /// Its numbers, checked before any work: the field and what was expected.
    pub fn validate(&self) -> Result<(), String> {
        if !(1..=MAX_COUNT).contains(&self.count) {
            return Err(format!("count: expected 1 to {MAX_COUNT} rooms, found {}", self.count));
        }
        if !(1..=MAX_BATCH).contains(&self.batch) {
            return Err(format!("batch: expected 1 to {MAX_BATCH} rooms sampled together, found {}", self.batch));
        }
        if let SamplerChoice::Ddim { steps, eta } = self.sampler {
            if steps == 0 {
                return Err("steps: expected at least 1 DDIM step".into());
            }
            if !(0.0..=1.0).contains(&eta) {
                return Err(format!("eta: expected 0 ≤ η ≤ 1 (0 deterministic, 1 ancestral), found {eta}"));
            }
        }
        let given = match &self.task {
            Task::Rearrange(o) | Task::Complete(o) => o.as_slice(),
            Task::Unconditional => &[],
        };
        for (i, o) in given.iter().enumerate() {
            hierrel_scene::scene::check_object(o)
                .map_err(|(field, expected)| format!("objects[{i}].{field}: expected {expected}"))?;
        }
        Ok(())
    }
}

impl Default for Request {
    fn default() -> Self {
        Self {
            count: 1,
            seed: 0,
            sampler: SamplerChoice::Ddim { steps: 50, eta: 1.0 },
            floors: Vec::new(),
            doors: Vec::new(),
            task: Task::Unconditional,
            guidance: GuidanceConfig::default(),
            batch: 64,
            id_prefix: "room".into(),
        }
    }
}

/// The known values of a task as `[slots, dim]` values and 0/1 mask (normalised).
/// Known values and their 0/1 mask, `slots × dim` each.
type KnownRows = (Vec<f32>, Vec<f32>);

fn known_rows(model: &LayoutModel, task: &Task) -> Result<Option<KnownRows>, ModelError> {
    let lay: SlotLayout = model.layout;
    let (objects, whole) = match task {
        Task::Unconditional => return Ok(None),
        Task::Rearrange(o) => (o, false),
        Task::Complete(o) => (o, true),
    };
    let what = if whole { "completion" } else { "rearrangement" };
    if objects.is_empty() {
        return Err(ModelError::Invalid(format!("{what}: expected at least one given object, found none")));
    }
    if objects.len() > lay.slots {
        return Err(ModelError::Invalid(format!(
            "{what}: at most {} objects for {}, found {}",
            lay.slots,
            lay.room,
            objects.len()
        )));
    }
    let probe = Scene {
        id: what.into(),
        room_type: lay.room,
        floor: FloorPlan::from_polygon(&[
            glam::DVec2::new(-1.0, -1.0),
            glam::DVec2::new(1.0, -1.0),
            glam::DVec2::new(1.0, 1.0),
        ]),
        doors: Vec::new(),
        ceiling_height: hierrel_scene::DEFAULT_CEILING_M,
        objects: objects.clone(),
        feature_source: FeatureSource::default(),
        split: None,
    };
    probe.validate().map_err(|e| ModelError::Invalid(format!("{what}: {e}")))?;
    let (values, _) =
        lay.encode(&probe, &model.card.bounds).map_err(|e| ModelError::Invalid(format!("{what}: {e}")))?;
    let dim = lay.dim();
    let mut mask = vec![0f32; lay.slots * dim];
    for (i, row) in mask.chunks_mut(dim).enumerate() {
        if i < objects.len() {
            if whole {
                row.fill(1.0);
            } else {
                // Class, size and feature known; translation and angle generated.
                row[SlotLayout::SIZE].fill(1.0);
                row[lay.class_range()].fill(1.0);
                row[lay.feature_range()].fill(1.0);
            }
        } else if !whole {
            // Rearrangement keeps the object set: the other slots stay empty.
            row.fill(1.0);
        }
    }
    Ok(Some((values, mask)))
}

/// For a model that leaves the feature out of the diffusion: the feature part of every
/// slot known and zero (as in training), on top of the task's known values.
fn with_fixed_features(model: &LayoutModel, known: Option<KnownRows>) -> Option<KnownRows> {
    if model.card.model.diffuse_features {
        return known;
    }
    let lay = model.layout;
    let n = lay.slots * lay.dim();
    let (mut values, mut mask) = known.unwrap_or_else(|| (vec![0.0; n], vec![0.0; n]));
    let fr = lay.feature_range();
    for (v, m) in values.chunks_mut(lay.dim()).zip(mask.chunks_mut(lay.dim())) {
        v[fr.clone()].fill(0.0);
        m[fr.clone()].fill(1.0);
    }
    Some((values, mask))
}

/// The shape variants features are retrieved from, for rooms whose features came
/// from the procedural mesh library (the synthetic data draws each object's variant
/// uniformly from its class's, so retrieval draws it so too). Other sources: `None`
/// (the generated objects' features are set to zero; export retrieves meshes by size).
fn feature_variants(source: &FeatureSource) -> Option<&'static hierrel_data::synth::ShapeVariants> {
    let procedural = hierrel_data::synth::procedural_variants();
    (procedural.source == *source).then_some(procedural)
}

/// Gives each object a variant of its class (model id and feature), drawn from a
/// stream seeded by `seed`.
fn retrieve_features(objects: &mut [SceneObject], variants: &hierrel_data::synth::ShapeVariants, seed: u64) {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0xFEA7_0000_0000_0000);
    for o in objects {
        if let Some(models) = variants.by_class.get(&o.class).filter(|m| !m.is_empty()) {
            let (id, f) = &models[rng.gen_range(0..models.len())];
            o.model_id = Some(id.clone());
            o.feature = *f;
        }
    }
}

/// `task` with its given objects in [`canonical_order`], and that order (slot `j`
/// holds given object `order[j]`).
fn canonical_task(task: &Task) -> (Task, Vec<usize>) {
    let sorted = |given: &[SceneObject]| {
        let order = canonical_order(given);
        (order.iter().map(|&i| given[i].clone()).collect::<Vec<_>>(), order)
    };
    match task {
        Task::Unconditional => (Task::Unconditional, Vec::new()),
        Task::Complete(g) => {
            let (objs, order) = sorted(g);
            (Task::Complete(objs), order)
        }
        Task::Rearrange(g) => {
            let (objs, order) = sorted(g);
            (Task::Rearrange(objs), order)
        }
    }
}

/// Puts the first `order.len()` objects (given objects in slot order) back in the
/// order they were given; generated objects follow.
fn restore_given_order(objects: &mut [SceneObject], order: &[usize]) {
    let k = order.len().min(objects.len());
    if k < order.len() {
        return; // (given slots are kept by the known mask, so never decoded as empty)
    }
    let slots: Vec<SceneObject> = objects[..k].to_vec();
    for (j, o) in slots.into_iter().enumerate() {
        objects[order[j]] = o;
    }
}

/// The axis snap ([`GuidanceConfig::axis_snap_degrees`]): each object whose yaw lies
/// within `degrees` of a multiple of 90° turned square to it (0: nothing changes).
pub fn snap_to_axes(objects: &mut [SceneObject], degrees: f64) {
    if degrees <= 0.0 {
        return;
    }
    for o in objects {
        if let Some(axis) = hierrel_scene::geometry::square_yaw_within(o.yaw as f64, degrees.to_radians()) {
            o.yaw = axis as f32;
        }
    }
}

/// The floor of a room generated without a floor plan: the smallest rectangle centred
/// on the room's origin that holds every object's footprint. The model places objects
/// in the frame it learnt, whose origin is the centre of the training floors' bounding
/// boxes, so the room it imagines is centred there; a rectangle drawn tight round the
/// objects instead would put the room's centre (where the FID-protocol render is
/// centred) wherever the objects' own middle falls, a shift the data's renders never
/// have (it cost a bedroom model 24 % of its FID and 0.03 of its SCA).
pub fn centred_footprint_rectangle(objects: &[SceneObject]) -> FloorPlan {
    let reach =
        objects.iter().flat_map(|o| o.footprint().corners()).fold(glam::DVec2::splat(0.05), |r, p| r.max(p.abs()));
    let reach = if reach.is_finite() { reach } else { glam::DVec2::ONE };
    FloorPlan::rectangle(-reach, reach)
}

/// Generated rooms with what the settle step did to each (empty when it did not run).
#[derive(Debug, Clone)]
pub struct Generation {
    /// The rooms, ids `<id_prefix>_0000` onwards, in request order.
    pub scenes: Vec<Scene>,
    /// One report per room, parallel to `scenes`; empty when the settle step was off.
    pub settle: Vec<SettleReport>,
}

/// Generates `req.count` rooms; `progress(done_rooms, total_rooms)`.
pub fn generate(
    model: &LayoutModel,
    req: &Request,
    progress: impl FnMut(usize, usize),
) -> Result<Vec<Scene>, ModelError> {
    Ok(generate_reported(model, req, progress)?.scenes)
}

/// The sampler a request names.
fn sampler_of(req: &Request) -> Box<dyn Sampler> {
    match req.sampler {
        SamplerChoice::Ddpm => Box::new(Ddpm),
        SamplerChoice::Ddim { steps, eta } => Box::new(Ddim { steps, eta }),
    }
}

/// Everything [`generate_reported`] checks before it samples: the request's numbers
/// ([`Request::validate`]) and its guidance settings against this model and sampler.
pub fn check_request(model: &LayoutModel, req: &Request) -> Result<(), ModelError> {
    req.validate().map_err(ModelError::Invalid)?;
    let room = model.layout.room;
    for (i, f) in req.floors.iter().enumerate() {
        let (lo, hi) = f.bounds();
        let size = hi - lo;
        room.check_floor_size(size.x, size.y).map_err(|e| ModelError::Invalid(format!("floors[{i}]: {e}")))?;
    }
    let n_steps = sampler_of(req).timesteps(&model.schedule).len();
    req.guidance.validate(n_steps, model.floor_conditioned()).map_err(ModelError::Invalid)
}

/// [`generate`] with the settle reports: checks the request ([`check_request`]) and
/// the floors against the model, then samples, decodes and settles each room.
pub fn generate_reported(
    model: &LayoutModel,
    req: &Request,
    mut progress: impl FnMut(usize, usize),
) -> Result<Generation, ModelError> {
    check_request(model, req)?;
    let lay = model.layout;
    let name = &model.card.name;
    let masks: Vec<Vec<u8>> = match (req.floors.is_empty(), model.floor_conditioned()) {
        (false, true) => {
            let masks: Vec<Vec<u8>> = req.floors.iter().map(|f| floor_mask(f, lay.room)).collect();
            if let Some(i) = masks.iter().position(|m| m.iter().all(|v| *v == 0)) {
                return Err(ModelError::Invalid(format!(
                    "floor {i}: the floor plan covers none of the ±{} m square the model sees (is it centred?)",
                    lay.room.render_half_extent()
                )));
            }
            masks
        }
        (true, true) => {
            return Err(ModelError::Invalid(format!(
                "model '{name}' is floor-conditioned: a floor plan is required (--floor FILE)"
            )))
        }
        (false, false) => {
            return Err(ModelError::Invalid(format!(
                "model '{name}' is unconditional: it cannot use a floor plan (use a floor-conditioned model)"
            )))
        }
        (true, false) => Vec::new(),
    };
    let outlines: Vec<Vec<[f32; 4]>> =
        if masks.is_empty() { Vec::new() } else { req.floors.iter().map(FloorEdges::outline_of).collect() };
    // Given objects go into the first slots in the canonical order the model learnt
    // (largest first); the rooms list them back in the order they were given.
    let (task, given_order) = canonical_task(&req.task);
    let known = with_fixed_features(model, known_rows(model, &task)?);
    // Models that leave the feature out of the diffusion retrieve it by class.
    let variants = (!model.card.model.diffuse_features).then(|| feature_variants(&model.card.feature_source)).flatten();
    let sampler = sampler_of(req);
    let n_steps = sampler.timesteps(&model.schedule).len();
    let gcfg = &req.guidance;
    let guided = gcfg.guided_steps(n_steps);
    let clip = gcfg.clip(n_steps);
    let clamp_floor = gcfg.floor_clamp && !req.floors.is_empty();
    let clamp_doors = gcfg.clamps_doors();
    // The wall snap needs the data's wall classes (a card's `walls`).
    let wall_gaps = (gcfg.wall_snap && !req.floors.is_empty() && !model.card.walls.is_empty())
        .then(|| wall_gap_table(&model.card.classes, &model.card.walls));
    let mut reports = Vec::new();
    let device = model.device();
    let (s, d) = (lay.slots as i64, lay.dim() as i64);
    let mut out = Vec::with_capacity(req.count);
    let batch = req.batch.max(1);
    let mut start = 0;
    while start < req.count {
        let n = batch.min(req.count - start);
        let kn = known.as_ref().map(|(v, m)| {
            let v = Tensor::from_slice(v).view([1, s, d]).expand([n as i64, s, d], false).to_device(device);
            let m = Tensor::from_slice(m).view([1, s, d]).expand([n as i64, s, d], false).to_device(device);
            (v, m)
        });
        let floor = (!masks.is_empty()).then(|| {
            let m: Vec<&[u8]> = (start..start + n).map(|i| masks[i % masks.len()].as_slice()).collect();
            let o: Vec<&[[f32; 4]]> = (start..start + n).map(|i| outlines[i % outlines.len()].as_slice()).collect();
            model.floor_input(&m, &o)
        });
        let spec = SampleSpec {
            shape: vec![n as i64, s, d],
            device,
            seed: req.seed,
            first_room: start as u64,
            prediction: model.prediction(),
            x0_clip: model.encoding().x0_clip,
            known: kn.as_ref().map(|(v, m)| Known { values: v, mask: m }),
        };
        let geo = if req.floors.is_empty() {
            GuideGeometry::none()
        } else {
            let fl: Vec<&FloorPlan> = (start..start + n).map(|i| &req.floors[i % req.floors.len()]).collect();
            let no_doors: Vec<Door> = Vec::new();
            let ds: Vec<&[Door]> =
                (start..start + n)
                    .map(|i| {
                        if req.doors.is_empty() {
                            no_doors.as_slice()
                        } else {
                            req.doors[i % req.doors.len()].as_slice()
                        }
                    })
                    .collect();
            if clamp_doors {
                GuideGeometry::clear_of_doors(&fl, &ds, device)
            } else {
                GuideGeometry::new(&fl, &ds, device)
            }
        };
        let movable = match &kn {
            Some((_, m)) => m.select(-1, 0).lt(0.5),
            None => Tensor::ones([n as i64, s], (Kind::Bool, device)),
        };
        let x = sample_guided(
            &model.schedule,
            sampler.as_ref(),
            &spec,
            |xt, t, x0_prev| model.forward_at(xt, t, floor.as_ref(), x0_prev),
            |st| {
                let bounds = &model.card.bounds;
                // The floor-support clamp first, the wall snap on the clamped layout
                // (every step), then guidance on the result (its last steps) and, after
                // a guided move, the clamp and the snap once more: the hard constraints
                // have the last word, so no guided step leaves a piece through a wall or
                // off the wall it stood on (guidance last let the final step's move
                // stand: R_out 0.061 and a tenth of the wall pieces off their walls
                // before the settle step, bedroom floors).
                let mut moved: Option<Tensor> = None;
                let add = |moved: &mut Option<Tensor>, d: Tensor| {
                    *moved = Some(match moved.take() {
                        Some(m) => m + d,
                        None => d,
                    })
                };
                let constrain = |moved: &mut Option<Tensor>| {
                    if clamp_floor {
                        let x0 = moved.as_ref().map(|m| st.x0 + m);
                        let x0 = x0.as_ref().unwrap_or(st.x0);
                        add(moved, floor_clamp_delta(x0, &movable, &geo, bounds, &lay));
                    }
                    if let Some(gaps) = &wall_gaps {
                        let x0 = moved.as_ref().map(|m| st.x0 + m);
                        add(moved, wall_snap_delta(x0.as_ref().unwrap_or(st.x0), &movable, &geo, bounds, &lay, gaps));
                    }
                };
                constrain(&mut moved);
                if guided > 0 && st.index + guided >= st.steps {
                    let x0 = moved.as_ref().map(|m| st.x0 + m);
                    let g = guidance_delta(gcfg, clip, x0.as_ref().unwrap_or(st.x0), &movable, &geo, bounds, &lay).0;
                    add(&mut moved, g);
                    constrain(&mut moved);
                }
                moved
            },
            |_, _| {},
        );
        let x = x.to_device(tch::Device::Cpu).to_kind(Kind::Float).contiguous();
        let flat: Vec<f32> = Vec::<f32>::try_from(x.flatten(0, -1))?;
        for (i, row) in flat.chunks_exact((s * d) as usize).enumerate() {
            let mut objects = lay.decode(row, &model.card.bounds);
            snap_to_axes(&mut objects, gcfg.axis_snap_degrees);
            // Given objects come back exactly as given (rearrangement: but where generated).
            match &task {
                Task::Complete(given) => objects.iter_mut().zip(given).for_each(|(o, g)| *o = g.clone()),
                Task::Rearrange(given) => objects
                    .iter_mut()
                    .zip(given)
                    .for_each(|(o, g)| *o = SceneObject { position: o.position, yaw: o.yaw, ..g.clone() }),
                Task::Unconditional => {}
            }
            restore_given_order(&mut objects, &given_order);
            if !model.card.model.diffuse_features {
                let generated = &mut objects[given_order.len()..];
                match &variants {
                    Some(v) => retrieve_features(generated, v, room_seed(req.seed, (start + i) as u64)),
                    None => generated.iter_mut().for_each(|o| o.feature = [0.0; hierrel_scene::FEATURE_DIM]),
                }
            }
            let k = start + i;
            let has_floor = !req.floors.is_empty();
            let doors = if req.doors.is_empty() { Vec::new() } else { req.doors[k % req.doors.len()].clone() };
            let mut scene = Scene {
                id: format!("{}_{:04}", req.id_prefix, k),
                room_type: lay.room,
                floor: if has_floor {
                    req.floors[k % req.floors.len()].clone()
                } else {
                    FloorPlan { polygons: Vec::new() }
                },
                doors,
                ceiling_height: hierrel_scene::DEFAULT_CEILING_M,
                objects,
                feature_source: model.card.feature_source.clone(),
                split: None,
            };
            if gcfg.settles() {
                let fixed: Vec<bool> = match &task {
                    Task::Complete(given) => (0..scene.objects.len()).map(|j| j < given.len()).collect(),
                    _ => Vec::new(),
                };
                let opts = hierrel_scene::settle::SettleOptions {
                    keep_on_floor: has_floor && gcfg.settle_options.keep_on_floor,
                    ..gcfg.settle_options.clone()
                };
                reports.push(settle(&mut scene, &fixed, &opts));
            }
            if !has_floor {
                scene.floor = centred_footprint_rectangle(&scene.objects);
            }
            out.push(scene);
        }
        start += n;
        progress(start, req.count);
    }
    Ok(Generation { scenes: out, settle: reports })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_axis_snap_squares_near_axis_yaws_and_leaves_turned_ones() {
        let deg = |d: f32| d.to_radians();
        let yaws = [deg(0.3), deg(-1.9), deg(91.5), deg(179.2), deg(-178.5), deg(5.0), deg(30.0), deg(2.1)];
        let mut objects: Vec<SceneObject> =
            yaws.iter().map(|&y| SceneObject::on_floor("double_bed", 0.0, 0.0, [1.0, 0.5, 1.0], y)).collect();
        let mut off = objects.clone();
        snap_to_axes(&mut off, 0.0);
        assert_eq!(off, objects, "0° leaves every yaw as generated");
        snap_to_axes(&mut objects, 2.0);
        let got: Vec<f32> = objects.iter().map(|o| o.yaw.to_degrees()).collect();
        let want = [0.0, 0.0, 90.0, 180.0, 180.0, 5.0, 30.0, 2.1];
        for (g, w) in got.iter().zip(want) {
            assert!((g - w).abs() < 1e-3, "{got:?} vs {want:?}");
        }
    }

    #[test]
    fn a_floorless_room_gets_a_floor_centred_on_the_origin() {
        // A bed against the +z side and a wardrobe at −x: the tight rectangle's centre
        // is off the origin; the floor is centred on it and holds both.
        let objects = vec![
            SceneObject::on_floor("double_bed", 0.5, 1.2, [1.0, 0.5, 1.1], 0.0),
            SceneObject::on_floor("wardrobe", -1.6, 0.0, [0.3, 1.0, 0.6], std::f32::consts::FRAC_PI_2),
        ];
        let floor = centred_footprint_rectangle(&objects);
        let (lo, hi) = floor.bounds();
        assert!((lo + hi).length() < 1e-6, "{lo} {hi}");
        assert!((hi.x - 2.2).abs() < 1e-5 && (hi.y - 2.3).abs() < 1e-5, "{hi}");
        assert!(objects.iter().all(|o| floor.inside_fraction(&o.footprint()) > 1.0 - 1e-5));
        // No objects: a small square at the origin, still a valid floor.
        let (lo, hi) = centred_footprint_rectangle(&[]).bounds();
        assert!((lo + hi).length() < 1e-9 && hi.x > 0.0 && hi.y > 0.0);
    }
}
