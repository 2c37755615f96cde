//! The `[losses]` table: weights and form of the triplet losses and of the baseline
//! regularisers; the losses themselves are `hierrel_model::relation_loss`.

/// How triangle IoU is computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum IouMethod {
    /// The paper's: soft IoU of SoftRas renders on a `res × res` grid.
    #[default]
    Raster,
    /// Exact IoU by polygon clipping (`hierrel_model::exact_iou`), no grid.
    Exact,
}

/// How a rebuilt triangle is compared with its ground truth (the paper's ablation
/// "IoU vs MSE vs pairwise").
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum LossForm {
    /// `1 − IoU` (the paper's), by [`IouMethod`].
    #[default]
    Iou,
    /// Pixel-level mean squared error of the two renders over the render window, by
    /// [`IouMethod`]: `raster`, of the two soft renders; `exact`, the limit of sharp
    /// renders at any resolution, the area of the two triangles' symmetric difference
    /// over the window's (no grid, the cost of the exact IoU).
    Mse,
    /// Mean absolute change of the triangle's three pairwise vertex distances, metres.
    Pairwise,
}

fn yes() -> bool {
    true
}

/// Weights and settings of the three losses (defaults: the paper's weights, IoU by
/// 128² renders, O2O and C2C centred, no rotation alignment).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RelationLossConfig {
    /// Weight of the O2R (object-to-region) triplet loss (paper: 0.025; 0 = off).
    /// Required in a `[losses]` table, like `o2o` and `c2c`.
    pub o2r: f64,
    /// Weight of the O2O (object-to-object) triplet loss (paper: 0.05; 0 = off).
    pub o2o: f64,
    /// Weight of the C2C (corner-to-corner) triplet loss (paper: 0.04; 0 = off).
    pub c2c: f64,
    /// How each rebuilt triangle is compared with its ground truth (absent: `iou`).
    #[serde(default)]
    pub form: LossForm,
    /// How `form = "iou"` and `form = "mse"` compare the two renders (absent:
    /// `raster`); `pairwise` ignores it.
    #[serde(default)]
    pub iou: IouMethod,
    /// Side of the soft-render grid, pixels (`res × res`; absent: 128, the paper's;
    /// 4 to [`crate::train::MAX_LOSS_RES`]), for the raster IoU and the MSE form.
    #[serde(default = "default_res")]
    pub res: i64,
    /// SoftRas blur of the soft renders: the sigmoid's scale on the squared distance
    /// to a triangle's edge, as a fraction of the squared half-size of the render
    /// window (absent: 1e-4; in (0, 1]); smaller is sharper.
    #[serde(default = "default_sigma")]
    pub sigma_ndc: f64,
    /// Centre O2O and C2C triangles before comparing (translation invariance; the
    /// paper's choice). O2R triangles are never centred.
    #[serde(default = "yes")]
    pub align_translation: bool,
    /// Rotate each predicted O2O/C2C triangle so the edge that is longest in the
    /// ground truth has the ground truth's direction (rotation invariance; the
    /// paper found it does not help).
    #[serde(default)]
    pub align_rotation: bool,
    /// Weight each room's triplet losses by its `ᾱ_t` (as DiffuScene weights its
    /// IoU term), so nearly pure-noise steps, whose `x̄0` is meaningless and whose
    /// gradients through `1/√ᾱ_t` are huge, barely count. The paper's text has no
    /// such weight (default off).
    #[serde(default)]
    pub alpha_bar_weight: bool,
    /// With `alpha_bar_weight`, each room's triplet losses are weighted by `ᾱ_t` to
    /// this power (≥ 1): a higher power keeps the triplets to nearly clean steps,
    /// where `x̄0` is a layout rather than the posterior mean of many.
    #[serde(default = "default_power")]
    pub alpha_bar_power: f64,
    /// Keep, under any `model.prediction` and `train.snr_weight_clip`, the balance
    /// the triplet losses have against the diffusion loss under plain ε-prediction:
    /// each room's triplet weight is multiplied by `λ(t) / SNR_t`, where `λ(t)` is the
    /// configured diffusion loss's weight on the `x̄0` error (ε: `SNR_t`, the identity;
    /// x0: 1, so `ᾱ_t` becomes `1 − ᾱ_t`; v: `SNR_t + 1`). Per step, the layout that
    /// minimises the diffusion and triplet losses together is then the one ε's
    /// training aims at. Off (the default): the weights as written, whose balance
    /// under x0 is `SNR_t` times ε's (the triplets dominate the nearly clean steps).
    /// The box-IoU and out-of-floor terms keep their weights (see
    /// `epsilon_balance_box_terms`).
    #[serde(default)]
    pub epsilon_balance: bool,
    /// The same per-step factor as `epsilon_balance`, `λ(t) / SNR_t`, on the box-IoU
    /// and out-of-floor terms. Both are one-sided (they charge an overlap or a corner
    /// across the wall, never a gap): at their written weights under x0 they weigh in
    /// full on the nearly clean steps, which ε's training hardly charges them on, and
    /// the model learns to keep a margin of its uncertainty from walls and neighbours.
    /// The identity under plain ε-prediction. Off by default.
    #[serde(default)]
    pub epsilon_balance_box_terms: bool,
    /// `epsilon_balance_box_terms` on the out-of-floor term alone; the box-IoU term
    /// keeps its written `ᾱ_t` weight. Under x0 the balanced box-IoU term charges the
    /// blurred layouts of the noisy steps and gives up the contact precision of the
    /// clean ones (the living-room floor baseline's Col_obj rose from 0.30 to 0.66,
    /// docs/results.md), while the balanced floor term brings wall pieces to their
    /// walls. Off by default; needs `floor` above 0; `epsilon_balance_box_terms`
    /// includes it.
    #[serde(default)]
    pub epsilon_balance_floor: bool,
    /// Weight of DiffuScene's box-IoU collision term (`hierrel_model::relation_loss::box_collision_loss`; its
    /// paper uses 0.1), a baseline regulariser, not a triplet loss. 0 = off.
    #[serde(default)]
    pub collision: f64,
    /// Weight of the out-of-floor term (`hierrel_model::floor::out_of_floor_loss`: metres
    /// by which `x̄0`'s footprint corners lie outside the floor, `ᾱ_t`-weighted), for
    /// floor-conditioned models; not a triplet loss. 0 = off.
    #[serde(default)]
    pub floor: f64,
    /// The out-of-floor term weights each room by `ᾱ_t` to this power (≥ 1).
    #[serde(default = "default_power")]
    pub floor_alpha_bar_power: f64,
    /// Weight of the wall-contact term (`hierrel_model::floor::wall_contact_loss`: for
    /// the objects whose ground-truth back stands against a wall, metres between `x̄0`'s
    /// signed back gap and the ground truth's), for floor-conditioned models; our
    /// addition, not a triplet loss of the paper. Never x0-balanced: it charges the
    /// nearly clean steps, where a wall piece's last centimetres are decided. 0 = off.
    #[serde(default)]
    pub wall: f64,
    /// The wall-contact term weights each room by `ᾱ_t` to this power (≥ 1).
    #[serde(default = "default_power")]
    pub wall_alpha_bar_power: f64,
}

/// The default of both `ᾱ_t` powers: plain `ᾱ_t` weighting.
fn default_power() -> f64 {
    1.0
}

fn default_res() -> i64 {
    128
}

fn default_sigma() -> f64 {
    1e-4
}

impl Default for RelationLossConfig {
    fn default() -> Self {
        Self {
            o2r: 0.025,
            o2o: 0.05,
            c2c: 0.04,
            form: LossForm::Iou,
            iou: IouMethod::Raster,
            res: 128,
            sigma_ndc: 1e-4,
            align_translation: true,
            align_rotation: false,
            alpha_bar_weight: false,
            alpha_bar_power: 1.0,
            epsilon_balance: false,
            epsilon_balance_box_terms: false,
            epsilon_balance_floor: false,
            collision: 0.0,
            floor: 0.0,
            floor_alpha_bar_power: 1.0,
            wall: 0.0,
            wall_alpha_bar_power: 1.0,
        }
    }
}

impl RelationLossConfig {
    /// No triplet loss at all (the ablation baseline).
    pub fn none() -> Self {
        Self { o2r: 0.0, o2o: 0.0, c2c: 0.0, ..Self::default() }
    }

    /// The three triplet-loss weights in kind order: `[o2r, o2o, c2c]`.
    pub fn weights(&self) -> [f64; 3] {
        [self.o2r, self.o2o, self.c2c]
    }

    /// Whether any triplet loss is on (a non-zero weight in [`Self::weights`]); the
    /// `collision` and `floor` regularisers do not count.
    pub fn any(&self) -> bool {
        self.weights().iter().any(|w| *w != 0.0)
    }

    /// Whether the box-IoU term takes the x0 balance `λ(t)/SNR_t`
    /// (`epsilon_balance_box_terms`).
    pub fn balances_collision(&self) -> bool {
        self.epsilon_balance_box_terms
    }

    /// Whether the out-of-floor term takes the x0 balance `λ(t)/SNR_t`
    /// (`epsilon_balance_box_terms`, or `epsilon_balance_floor` for this term alone).
    pub fn balances_floor(&self) -> bool {
        self.epsilon_balance_box_terms || self.epsilon_balance_floor
    }
}
