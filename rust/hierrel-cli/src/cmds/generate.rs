//! `hierrel generate`: rooms from a trained model (unconditional, floor-conditioned,
//! rearrangement with --objects, completion with --keep). The request runner it
//! uses, [`run_request`], serves `hierrel serve` too.

mod runner;

pub use runner::{run_request, ModelCache, RequestOrigin};

use crate::common::{device, progress, set_threads};
use anyhow::{bail, Result};
use clap::Args;
use hierrel_config::request::{FloorSpec, GenerateRequest, GuidanceOverrides, SamplerKind, TaskKind};
use hierrel_model::guidance::GuidanceMode;
use hierrel_scene::io as sio;
use hierrel_scene::RoomType;
use indicatif::ProgressBar;
use std::path::PathBuf;

/// The arguments of `hierrel generate`.
#[derive(Args)]
pub struct GenerateArgs {
    /// A request file (JSON, docs/schema/request.schema.json; `hierrel schema request`
    /// prints the schema): every setting below in one document. Flags given beside it
    /// override its fields.
    #[arg(long)]
    request: Option<PathBuf>,
    /// A model folder or the name of a shipped model (assets/models/NAME). Default:
    /// <room>-uncond, or <room>-floor with --floor.
    #[arg(long)]
    model: Option<String>,
    /// Room type (checked against the model's).
    #[arg(long)]
    room: Option<RoomType>,
    /// Rooms to generate [default: 1].
    #[arg(long)]
    count: Option<usize>,
    /// [default: 0]
    #[arg(long)]
    seed: Option<u64>,
    /// Floor plans: a scene file or folder; room i takes the floor of scene i mod N.
    #[arg(long)]
    floor: Option<PathBuf>,
    /// Rearrangement: re-place the objects of this scene file (its first room).
    #[arg(long, conflicts_with = "keep")]
    objects: Option<PathBuf>,
    /// Completion: keep the objects of this scene file (its first room), add the rest.
    #[arg(long)]
    keep: Option<PathBuf>,
    /// ddim, or ddpm (all steps, the paper's) [default: ddim].
    #[arg(long, value_enum)]
    sampler: Option<SamplerArg>,
    /// DDIM steps [default: 50].
    #[arg(long)]
    steps: Option<usize>,
    /// DDIM η: 0 deterministic, 1 ancestral on the respaced schedule (both are
    /// reproducible by seed) [default: 1].
    #[arg(long)]
    eta: Option<f64>,
    /// Rooms sampled together [default: 64].
    #[arg(long)]
    batch: Option<usize>,
    #[command(flatten)]
    guidance: GuidanceArgs,
    /// Output folder: one <id>.json and <id>.png per room, sheet.png, and
    /// settle.json (how far the settle step moved each room's objects).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Skip the PNG renders.
    #[arg(long)]
    no_render: bool,
    /// Replace the rooms an earlier run left in --out (without it, such a folder is
    /// refused: old rooms would stay beside the new ones and be counted with them).
    #[arg(long)]
    overwrite: bool,
    /// Sample on CPU even when a GPU is visible.
    #[arg(long)]
    cpu: bool,
    /// libtorch threads [default: the cores not busy at start, from the load average].
    #[arg(long)]
    threads: Option<usize>,
}

/// `--sampler`.
#[derive(Clone, Copy, clap::ValueEnum)]
enum SamplerArg {
    Ddim,
    Ddpm,
}

/// Physical guidance and the settle step (defaults: the model card's `guidance`,
/// else guidance `all` with the settle step).
#[derive(Args, Clone, Default)]
pub struct GuidanceArgs {
    /// none (raw samples: no guidance, no settle; floor models keep the floor clamp), collision, floor
    /// (out-of-floor and doors; floor-conditioned models) or all.
    #[arg(long)]
    pub guidance: Option<GuidanceMode>,
    /// Weight of the collision penalty (the penalties are all m²; weights trade them
    /// off where several act on one object; 0 switches one off; default 1).
    #[arg(long)]
    pub collision_weight: Option<f64>,
    /// Weight of the out-of-floor penalty.
    #[arg(long)]
    pub floor_weight: Option<f64>,
    /// Weight of the door-clearance penalty.
    #[arg(long)]
    pub door_weight: Option<f64>,
    /// Guide the angles too (radians per m² per radian; 0: translations only).
    #[arg(long)]
    pub angle_weight: Option<f64>,
    /// Guided steps at the end of sampling (default: a fifth of the sampler's steps).
    #[arg(long)]
    pub guidance_steps: Option<usize>,
    /// Largest move per guided step along x and z, metres (default 2 m / steps: 0.2 m for DDIM-50).
    #[arg(long)]
    pub guidance_clip: Option<f64>,
    /// The settle step after sampling: true or false (default: on unless --guidance none).
    #[arg(long)]
    pub settle: Option<bool>,
    /// In the settle step, turn every near-axis yaw (within 10°) square to the axis
    /// where that adds no conflict (default: the card's setting, else false).
    #[arg(long)]
    pub square_up: Option<bool>,
    /// The floor-support clamp, true or false (floor models; default true, with
    /// --guidance none too): every step's denoised layout keeps each footprint inside
    /// the floor (out of an L's notch too), as it is clipped to the data's range.
    #[arg(long)]
    pub floor_clamp: Option<bool>,
    /// The wall snap, true or false (floor models whose card lists wall classes;
    /// default true, with --guidance none too): every step's denoised layout moves
    /// each wall piece whose back is within 0.5 m of a wall onto it, at the data's gap.
    #[arg(long)]
    pub wall_snap: Option<bool>,
    /// The door clamp, true or false (floor models, with the floor clamp; default
    /// false): every step's denoised layout keeps each piece below 2 m out of the
    /// doors' clearances where it fits beside them (else the settle step clears them).
    #[arg(long)]
    pub door_clamp: Option<bool>,
    /// The axis snap, degrees (default 2, with --guidance none too; 0: off): each
    /// object whose yaw is within this of a multiple of 90° is turned square to it
    /// (the data stands 93–99 % of its objects exactly square).
    #[arg(long, value_name = "DEGREES")]
    pub axis_snap: Option<f64>,
}

impl GuidanceArgs {
    /// The changes these flags ask for.
    fn overrides(&self) -> GuidanceOverrides {
        GuidanceOverrides {
            mode: self.guidance,
            collision_weight: self.collision_weight,
            floor_weight: self.floor_weight,
            door_weight: self.door_weight,
            angle_weight: self.angle_weight,
            last_steps: self.guidance_steps,
            clip_m: self.guidance_clip,
            settle: self.settle,
            square_up: self.square_up,
            floor_clamp: self.floor_clamp,
            wall_snap: self.wall_snap,
            door_clamp: self.door_clamp,
            axis_snap_degrees: self.axis_snap,
        }
    }
}

impl GenerateArgs {
    /// The request these flags (on top of `--request`'s file, if any) make. Scene files
    /// named by --floor, --objects and --keep are read into it.
    fn request(&self) -> Result<GenerateRequest> {
        let mut r = match &self.request {
            Some(p) => GenerateRequest::load(p)?,
            None => GenerateRequest::default(),
        };
        if self.model.is_some() {
            r.model = self.model.clone();
        }
        if self.room.is_some() {
            r.room = self.room;
        }
        if let Some(v) = self.count {
            r.count = v;
        }
        if let Some(v) = self.seed {
            r.seed = v;
        }
        if let Some(v) = self.sampler {
            r.sampler = match v {
                SamplerArg::Ddim => SamplerKind::Ddim,
                SamplerArg::Ddpm => SamplerKind::Ddpm,
            };
        }
        if let Some(v) = self.steps {
            r.steps = v;
        }
        if let Some(v) = self.eta {
            r.eta = v;
        }
        if let Some(v) = self.batch {
            r.batch = v;
        }
        r.guidance = self.guidance.overrides().over(&r.guidance);
        if let Some(p) = &self.floor {
            let s = sio::load_scenes(p)?;
            if s.is_empty() {
                bail!("{}: no rooms to take a floor plan from", p.display());
            }
            r.floors = s.into_iter().map(|s| FloorSpec { floor: s.floor, doors: s.doors }).collect();
        }
        for (path, task) in [(&self.objects, TaskKind::Rearrange), (&self.keep, TaskKind::Complete)] {
            if let Some(p) = path {
                let scenes = sio::load_scenes(p)?;
                let Some(s) = scenes.into_iter().next() else { bail!("{}: no rooms", p.display()) };
                if let Some(room) = r.room {
                    if s.room_type != room {
                        bail!("{}: room '{}' is a {}, the request is for {room}", p.display(), s.id, s.room_type);
                    }
                }
                r.task = task;
                r.objects = s.objects;
                if r.room.is_none() && r.model.is_none() {
                    r.room = Some(s.room_type);
                }
            }
        }
        if self.out.is_some() {
            r.out = self.out.clone();
        }
        if self.no_render {
            r.render = false;
        }
        if self.overwrite {
            r.overwrite = true;
        }
        Ok(r)
    }
}

/// `FILE: ` when the request came from a file (its errors then name it).
fn request_origin(a: &GenerateArgs) -> String {
    a.request.as_ref().map(|p| format!("{}: ", p.display())).unwrap_or_default()
}

/// Runs `hierrel generate`: one request, from the flags and `--request`'s file.
pub fn run(a: GenerateArgs) -> Result<()> {
    // The request first: nothing is loaded or locked for one that cannot run.
    let r = a.request()?;
    let origin = RequestOrigin { prefix: request_origin(&a), flags: a.request.is_none() };
    if r.out.is_none() {
        bail!("{}--out: expected an output folder", origin.prefix);
    }
    set_threads(a.threads)?;
    let mut models = ModelCache::new(device(a.cpu));
    let mut pb: Option<ProgressBar> = None;
    let done = run_request(&r, &origin, &mut models, &mut |done, total| {
        pb.get_or_insert_with(|| progress(total, "generate")).set_position(done as u64)
    })?;
    if let Some(pb) = pb {
        pb.finish_and_clear();
    }
    if let Some(sum) = &done.settle_summary {
        println!(
            "settle: moved objects {:.3} m on average, at most {:.3} m; {} of {} rooms left with a conflict",
            sum.mean_moved_m,
            sum.max_moved_m,
            sum.unresolved_rooms,
            done.scenes.len()
        );
    }
    println!("{}", done.summary);
    Ok(())
}
