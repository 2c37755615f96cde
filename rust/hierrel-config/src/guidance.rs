//! Sampling-time guidance and settle settings (a model card's `guidance`, a training
//! configuration's `[guidance]`, the CLI's `--guidance*` flags); the guidance itself is
//! `hierrel_model::guidance`.

use hierrel_scene::settle::SettleOptions;
use serde::{Deserialize, Serialize};

/// Total travel (m) the default clip allows over the guided steps.
pub const DEFAULT_TRAVEL_M: f64 = 2.0;

/// Which penalties guide sampling.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default, schemars::JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum GuidanceMode {
    /// Raw sampling: no guidance (and no settle unless asked for).
    None,
    /// Pairwise footprint overlap only.
    Collision,
    /// Out-of-floor and door clearance only (floor-conditioned models).
    Floor,
    /// Every penalty that applies: collision, and floor and doors when there is a floor.
    #[default]
    All,
}

impl GuidanceMode {
    /// Whether the collision penalty guides sampling (`collision` and `all`).
    pub fn collision(self) -> bool {
        matches!(self, GuidanceMode::Collision | GuidanceMode::All)
    }
    /// Whether the out-of-floor and door-clearance penalties guide sampling (`floor`
    /// and `all`; they act only where the room has a floor).
    pub fn floor(self) -> bool {
        matches!(self, GuidanceMode::Floor | GuidanceMode::All)
    }
}

impl std::str::FromStr for GuidanceMode {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "none" => Ok(Self::None),
            "collision" => Ok(Self::Collision),
            "floor" => Ok(Self::Floor),
            "all" => Ok(Self::All),
            other => Err(format!("expected none, collision, floor or all, found '{other}'")),
        }
    }
}

impl std::fmt::Display for GuidanceMode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::None => "none",
            Self::Collision => "collision",
            Self::Floor => "floor",
            Self::All => "all",
        })
    }
}

/// Guidance and settle settings (a model card's `guidance`, a training config's
/// `[guidance]`, the CLI's `--guidance*` flags).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GuidanceConfig {
    /// Which penalties guide sampling (default: all); `none` also turns the settle
    /// step off unless `settle` says otherwise.
    pub mode: GuidanceMode,
    /// Weight of the collision penalty (dimensionless; the terms are all m², and a
    /// weight sets how they trade off where several act on one object; 0 switches it off).
    pub collision_weight: f64,
    /// Weight of the out-of-floor penalty.
    pub floor_weight: f64,
    /// Weight of the door-clearance penalty.
    pub door_weight: f64,
    /// Radians turned per m² of penalty per radian (0: angles are not guided).
    pub angle_weight: f64,
    /// Guided steps at the end of sampling (default: a fifth of the sampler's steps).
    pub last_steps: Option<usize>,
    /// Largest move per guided step along x and along z, metres (default:
    /// [`DEFAULT_TRAVEL_M`] / `last_steps`).
    pub clip_m: Option<f64>,
    /// Run the settle step after sampling (default: on unless `mode` is `none`).
    pub settle: Option<bool>,
    /// How the settle step works when it runs ([`GuidanceConfig::settles`]).
    pub settle_options: SettleOptions,
    /// The floor-support clamp (floor-conditioned models; default on, in raw sampling
    /// too): at every step each real object's position in `x̄0` is clamped so its
    /// footprint lies on the floor (its inner rectangles: an L's two arms), as `x̄0` is clipped to the data's
    /// range ±1 (`hierrel_model::guidance::floor_clamp_delta`). Not guidance: no
    /// penalty, no gradient; off gives the network's positions as they are.
    pub floor_clamp: bool,
    /// The wall snap (floor-conditioned models whose card lists its wall classes,
    /// `walls`; default on, in raw sampling too): at every step, after the clamp, each
    /// real object of a wall class whose back faces a wall (within 20°) at most 0.5 m
    /// away is moved square to that wall until its back stands at the data's gap
    /// (`hierrel_model::guidance::wall_snap_delta`). The data stands every such piece
    /// against its wall; the network leaves them ±5–30 cm off it. Off gives the
    /// network's distances as they are.
    pub wall_snap: bool,
    /// The door clamp (floor-conditioned models, with the floor clamp; default off):
    /// the floor clamp also keeps every object below 2 m out of the doors' clearance
    /// zones where it fits beside them (`hierrel_model::guidance::floor_clamp_delta`).
    /// The network sees the floor but not its doors, and stands a piece across one in
    /// 44–68 % of the raw rooms; this takes them out as it samples, and the network
    /// furnishes the room around the cleared door (the default sampling leaves them to
    /// the settle step). Off by default: it costs 3–7 % of FID (docs/results.md,
    /// "Doors").
    pub door_clamp: bool,
    /// The axis snap (every model; default 2°, in raw sampling too; 0 turns it off):
    /// each generated object whose yaw lies within this many degrees of a multiple of
    /// 90° is turned square to it as the layout is decoded, before the settle step.
    /// 93–99 % of the data's objects stand exactly square; the networks leave them
    /// 0.3° off on the median and 2° at the 99th percentile, which the scene
    /// classifier sees (a bedroom model's SCA 0.790 → 0.735) where people barely do.
    /// The data's turned pieces (2–20°) are left as generated. Turning a box square
    /// about its centre keeps it inside any axis-aligned rectangle that held it.
    pub axis_snap_degrees: f64,
}

/// The default [`GuidanceConfig::axis_snap_degrees`].
pub const DEFAULT_AXIS_SNAP_DEGREES: f64 = 2.0;

impl Default for GuidanceConfig {
    fn default() -> Self {
        Self {
            mode: GuidanceMode::All,
            collision_weight: 1.0,
            floor_weight: 1.0,
            door_weight: 1.0,
            angle_weight: 0.0,
            last_steps: None,
            clip_m: None,
            settle: None,
            settle_options: SettleOptions::default(),
            floor_clamp: true,
            wall_snap: true,
            door_clamp: false,
            axis_snap_degrees: DEFAULT_AXIS_SNAP_DEGREES,
        }
    }
}

impl GuidanceConfig {
    /// Raw sampling: no guidance, no settle.
    pub fn none() -> Self {
        Self { mode: GuidanceMode::None, ..Self::default() }
    }

    /// Whether the floor clamp keeps door clearances free too (`door_clamp`, with the
    /// floor clamp on).
    pub fn clamps_doors(&self) -> bool {
        self.floor_clamp && self.door_clamp
    }

    /// Whether the settle step runs.
    pub fn settles(&self) -> bool {
        self.settle.unwrap_or(self.mode != GuidanceMode::None)
    }

    /// The guided steps for a sampler of `steps` steps.
    pub fn guided_steps(&self, steps: usize) -> usize {
        if self.mode == GuidanceMode::None {
            return 0;
        }
        self.last_steps.unwrap_or_else(|| (steps / 5).max(1))
    }

    /// The per-step clip (m) for a sampler of `steps` steps.
    pub fn clip(&self, steps: usize) -> f64 {
        self.clip_m.unwrap_or_else(|| DEFAULT_TRAVEL_M / self.guided_steps(steps).max(1) as f64)
    }

    /// Checks every number against a sampler of `steps` steps and whether the model
    /// sees a floor; errors name the setting.
    pub fn validate(&self, steps: usize, floor_conditioned: bool) -> Result<(), String> {
        for (name, v) in [
            ("guidance.collision_weight", self.collision_weight),
            ("guidance.floor_weight", self.floor_weight),
            ("guidance.door_weight", self.door_weight),
            ("guidance.angle_weight", self.angle_weight),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("{name}: expected a finite weight ≥ 0, found {v}"));
            }
        }
        if let Some(c) = self.clip_m {
            if !(c.is_finite() && c > 0.0 && c <= 10.0) {
                return Err(format!("guidance.clip_m: expected metres in (0, 10], found {c}"));
            }
        }
        if let Some(k) = self.last_steps {
            if k == 0 || k > steps {
                return Err(format!(
                    "guidance.last_steps: expected 1 to {steps} (the sampler's steps), found {k} (use guidance 'none' for raw sampling)"
                ));
            }
        }
        if self.mode == GuidanceMode::Floor && !floor_conditioned {
            return Err("guidance 'floor': the model is unconditional and has no floor plan to keep to (use 'collision' or 'all')".into());
        }
        let s = &self.settle_options;
        if s.max_iterations > 1000 || !(s.margin_m.is_finite() && (0.0..=0.1).contains(&s.margin_m)) {
            return Err(format!(
                "guidance.settle_options: expected max_iterations ≤ 1000 and margin_m in [0, 0.1] m, found {} and {}",
                s.max_iterations, s.margin_m
            ));
        }
        if !(self.axis_snap_degrees.is_finite() && (0.0..=10.0).contains(&self.axis_snap_degrees)) {
            return Err(format!(
                "guidance.axis_snap_degrees: expected 0 (off) to 10 degrees, found {}",
                self.axis_snap_degrees
            ));
        }
        if !(s.snap_degrees.is_finite() && (0.0..=45.0).contains(&s.snap_degrees)) {
            return Err(format!("guidance.settle_options.snap_degrees: expected 0 to 45, found {}", s.snap_degrees));
        }
        Ok(())
    }
}
