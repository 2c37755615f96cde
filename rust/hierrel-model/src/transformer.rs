//! The transformer denoiser over the object set (DiT-style, as MiDiffusion's and
//! InstructScene's): each slot is a token (its part embeddings, a learned slot
//! embedding and, for floor models, the slot's floor context); every layer is full
//! multi-head self-attention across the slots and an MLP, each behind a LayerNorm
//! whose shift and scale, and a gate on its output, come from the time embedding
//! (plus the floor's global vector) — adaLN-zero: the gates start at zero, so every
//! layer starts as the identity.
//!
//! With `relative_geometry` (preset `relational`) every attention layer also reads
//! the pair geometry of the slots, [`pair_geometry`] of the input boxes, through a
//! small shared MLP: a per-head bias on the attention logits (which slot to look at:
//! the bed beside me) and a term in the values (where it is, in my own frame). Both
//! start at zero, so a `relational` network starts as the plain transformer and can
//! be warm-started from one.

use crate::denoiser::{mlp, pair_attention, slot_attention, timestep_embedding, Context, DenoiserConfig, PartCodec};
use hierrel_data::dataset::SlotLayout;
use tch::nn::{self, Module};
use tch::{Kind, Tensor};

/// Number of pair-geometry features per ordered slot pair.
pub const PAIR_FEATURES: i64 = 8;
/// Width of the pair MLP's output, shared by every layer.
const PAIR_WIDTH: i64 = 32;

/// The geometry of slot `j` seen from slot `i`, `[B, S, S, 8]` from the slot vectors
/// `[B, S, dim]` (their box part `[translation | size | cos, sin]`, in the model's
/// unit numbers): `j`'s offset from `i` (x, y, z); its x/z offset in `i`'s frame
/// (the angle convention of [`hierrel_data::dataset::rotate_quarter`], so a quarter
/// turn of the room leaves it unchanged); `j`'s yaw relative to `i`'s (cos, sin); and
/// their ground-plane distance. The angle pair is normalised, as noisy inputs are off
/// the unit circle.
pub fn pair_geometry(x: &Tensor) -> Tensor {
    let t = x.narrow(-1, 0, 3);
    let a = x.narrow(-1, 6, 2);
    let a = &a / (a.square().sum_dim_intlist(-1, true, Kind::Float) + 1e-6).sqrt();
    let d = t.unsqueeze(1) - t.unsqueeze(2); // [B, i, j, 3] = t_j − t_i
    let (dx, dz) = (d.select(-1, 0), d.select(-1, 2));
    let (ci, si) = (a.select(-1, 0).unsqueeze(2), a.select(-1, 1).unsqueeze(2)); // [B, S, 1]
    let (cj, sj) = (a.select(-1, 0).unsqueeze(1), a.select(-1, 1).unsqueeze(1)); // [B, 1, S]
    let lx = &ci * &dx - &si * &dz;
    let lz = &si * &dx + &ci * &dz;
    let cr = &ci * &cj + &si * &sj;
    let sr = &ci * &sj - &si * &cj;
    let dist = (dx.square() + dz.square() + 1e-6).sqrt();
    Tensor::cat(&[d, Tensor::stack(&[lx, lz, cr, sr, dist], -1)], -1)
}

fn zero_linear(p: nn::Path, i: i64, o: i64) -> nn::Linear {
    nn::linear(
        p,
        i,
        o,
        nn::LinearConfig { ws_init: nn::Init::Const(0.0), bs_init: Some(nn::Init::Const(0.0)), bias: true },
    )
}

/// LayerNorm over the last axis without learned affine (adaLN supplies it).
fn layer_norm(x: &Tensor) -> Tensor {
    let w = x.size().last().copied().unwrap_or(1);
    x.layer_norm([w], None::<Tensor>, None::<Tensor>, 1e-6, false)
}

/// `x·(1 + scale) + shift` with `[B, C]` modulation broadcast over the slots.
fn modulate(x: &Tensor, shift: &Tensor, scale: &Tensor) -> Tensor {
    x * (scale.unsqueeze(1) + 1.0) + shift.unsqueeze(1)
}

/// A layer's reading of the pair features: logit bias per head, value term.
struct PairTerms {
    bias: nn::Linear,
    values: nn::Linear,
}

struct Layer {
    ada: nn::Linear,
    qkv: nn::Linear,
    proj: nn::Linear,
    fc1: nn::Linear,
    fc2: nn::Linear,
    pair: Option<PairTerms>,
    heads: i64,
}

impl Layer {
    fn new(p: nn::Path, width: i64, cond: i64, heads: i64, pairs: bool) -> Self {
        Self {
            ada: zero_linear(&p / "ada", cond, 6 * width),
            qkv: nn::linear(&p / "qkv", width, 3 * width, Default::default()),
            proj: nn::linear(&p / "proj", width, width, Default::default()),
            fc1: nn::linear(&p / "fc1", width, 4 * width, Default::default()),
            fc2: nn::linear(&p / "fc2", 4 * width, width, Default::default()),
            pair: pairs.then(|| PairTerms {
                bias: zero_linear(&p / "pair_bias", PAIR_WIDTH, heads),
                values: zero_linear(&p / "pair_values", PAIR_WIDTH, width),
            }),
            heads,
        }
    }

    /// `pairs`: the pair MLP's output `[B, S, S, PAIR_WIDTH]` (relational networks).
    fn forward(&self, x: &Tensor, c: &Tensor, pairs: Option<&Tensor>) -> Tensor {
        let m = self.ada.forward(&c.silu()).chunk(6, -1);
        let h = modulate(&layer_norm(x), &m[0], &m[1]);
        let qkv = self.qkv.forward(&h);
        let att = match (&self.pair, pairs) {
            (Some(pt), Some(g)) => {
                pair_attention(&qkv, self.heads, &pt.bias.forward(g).permute([0, 3, 1, 2]), &pt.values.forward(g))
            }
            _ => slot_attention(&qkv, self.heads, false),
        };
        let a = self.proj.forward(&att);
        let x = x + a * m[2].unsqueeze(1);
        let h = modulate(&layer_norm(&x), &m[3], &m[4]);
        let f = self.fc2.forward(&self.fc1.forward(&h).gelu("tanh"));
        &x + f * m[5].unsqueeze(1)
    }
}

/// The transformer denoiser: `base` is the token width, `blocks` the number of layers.
pub struct SetTransformer {
    parts: PartCodec,
    inp: nn::Linear,
    slot_emb: Tensor,
    time_mlp: nn::Sequential,
    cond: nn::Linear,
    layers: Vec<Layer>,
    /// The pair MLP of relational networks.
    pair_mlp: Option<nn::Sequential>,
    out_ada: nn::Linear,
    embed: i64,
    width: i64,
}

impl SetTransformer {
    /// The transformer with its parameters freshly initialised under `p`: token width
    /// `cfg.base`, `cfg.blocks` layers (at least 1) of `cfg.heads` heads, and the pair
    /// MLP when `cfg.relative_geometry`.
    pub fn new(p: &nn::Path, layout: SlotLayout, cfg: &DenoiserConfig) -> Self {
        let (w, e) = (cfg.base, cfg.embed);
        Self {
            parts: PartCodec::new(p, layout, cfg.part_dim, w),
            inp: nn::linear(p / "inp", 3 * cfg.part_dim, w, Default::default()),
            slot_emb: p.randn("slot_emb", &[layout.slots as i64, w], 0.0, 0.02),
            time_mlp: mlp(p / "time_mlp", e, 4 * e, e),
            cond: nn::linear(p / "cond", e, w, Default::default()),
            layers: (0..cfg.blocks.max(1))
                .map(|l| Layer::new(p / format!("layer{l}"), w, w, cfg.heads, cfg.relative_geometry))
                .collect(),
            pair_mlp: cfg.relative_geometry.then(|| mlp(p / "pair_mlp", PAIR_FEATURES, PAIR_WIDTH, PAIR_WIDTH)),
            out_ada: zero_linear(p / "out_ada", w, 2 * w),
            embed: e,
            width: w,
        }
    }

    /// Widths of the [`Context`] parts: (global, per slot).
    pub fn context_dims(&self) -> (i64, i64) {
        (self.embed, self.width)
    }

    /// `x_t` `[B, slots, dim]`, steps `[B]` (int64) and an optional [`Context`] (the
    /// floor plan's) → network output of the same shape as `x_t`.
    pub fn forward(&self, x: &Tensor, t: &Tensor, context: Option<&Context>) -> Tensor {
        let s = x.size()[1];
        let mut temb = self.time_mlp.forward(&timestep_embedding(t, self.embed));
        if let Some(c) = context {
            temb += &c.global;
        }
        let c = self.cond.forward(&temb); // [B, W]
        let mut h = self.inp.forward(&self.parts.encode(x)) + self.slot_emb.narrow(0, 0, s).unsqueeze(0);
        if let Some(ctx) = context {
            h += &ctx.slots;
        }
        let pairs = self.pair_mlp.as_ref().map(|m| m.forward(&pair_geometry(x)).silu());
        for layer in &self.layers {
            h = layer.forward(&h, &c, pairs.as_ref());
        }
        let m = self.out_ada.forward(&c.silu()).chunk(2, -1);
        let h = modulate(&layer_norm(&h), &m[0], &m[1]);
        self.parts.decode(&h)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::denoiser::{parameter_count, Denoiser};
    use hierrel_scene::RoomType;
    use tch::{Device, Kind};

    #[test]
    fn shapes_identity_start_slot_mixing_and_gradients() {
        let vs = nn::VarStore::new(Device::Cpu);
        let lay = SlotLayout::new(RoomType::LivingRoom);
        let net = Denoiser::new(&vs.root(), lay, &DenoiserConfig::transformer());
        let n = parameter_count(&vs) as f64;
        assert!((1.0e6..3.5e6).contains(&n), "{n} parameters");
        let Denoiser::Transformer(tr) = &net else { panic!("a transformer") };
        let x = Tensor::randn([3, lay.slots as i64, lay.dim() as i64], (Kind::Float, Device::Cpu));
        let t = Tensor::from_slice(&[0i64, 500, 999]);
        let y = net.forward(&x, &t, None);
        assert_eq!(y.size(), x.size());
        // adaLN-zero: every layer starts as the identity, so before training the
        // output is the decoders of the (normalised) input tokens: slot 1 does not
        // depend on slot 0 yet.
        let x2 = x.copy();
        let _ = x2.get(0).get(0).fill_(3.0);
        let d0 = (net.forward(&x2, &t, None).get(0).get(1) - y.get(0).get(1)).abs().max().double_value(&[]);
        assert_eq!(d0, 0.0);
        // Once the gates open, slots talk through attention, and time matters.
        tch::no_grad(|| {
            for (name, mut v) in vs.variables() {
                if name.contains("ada") {
                    let _ = v.normal_(0.0, 0.05);
                }
            }
        });
        let y = net.forward(&x, &t, None);
        let d1 = (net.forward(&x2, &t, None).get(0).get(1) - y.get(0).get(1)).abs().max().double_value(&[]);
        assert!(d1 > 0.0);
        let t2 = Tensor::from_slice(&[900i64, 500, 999]);
        assert!((net.forward(&x, &t2, None).get(0) - y.get(0)).abs().max().double_value(&[]) > 0.0);
        // Every parameter gets a gradient.
        net.forward(&x, &t, None).square().mean(Kind::Float).backward();
        for (name, v) in vs.variables() {
            assert!(v.grad().defined() && v.grad().abs().sum(Kind::Float).double_value(&[]) > 0.0, "{name}");
        }
        assert_eq!(tr.context_dims(), (128, 128));
    }

    /// Slot vectors with random boxes (unit yaw vectors) for `room`.
    fn random_slots(lay: SlotLayout, b: i64) -> Tensor {
        let x = Tensor::randn([b, lay.slots as i64, lay.dim() as i64], (Kind::Float, Device::Cpu));
        let yaw = Tensor::rand([b, lay.slots as i64], (Kind::Float, Device::Cpu)) * std::f64::consts::TAU;
        x.narrow(-1, 6, 1).copy_(&yaw.cos().unsqueeze(-1));
        x.narrow(-1, 7, 1).copy_(&yaw.sin().unsqueeze(-1));
        x
    }

    #[test]
    fn pair_geometry_is_the_offset_in_the_first_slots_frame_and_ignores_room_turns() {
        let lay = SlotLayout::new(RoomType::Bedroom);
        let x = random_slots(lay, 2);
        let g = pair_geometry(&x);
        let s = lay.slots as i64;
        assert_eq!(g.size(), vec![2, s, s, PAIR_FEATURES]);
        // A slot at yaw 0 sees another 1 unit along +x at local (1, 0), yaw 90° as
        // relative (cos, sin) = (0, 1).
        let two = Tensor::zeros([1, 2, lay.dim() as i64], (Kind::Float, Device::Cpu));
        two.get(0).get(0).narrow(0, 6, 2).copy_(&Tensor::from_slice(&[1.0f32, 0.0]));
        let _ = two.get(0).get(1).narrow(0, 0, 1).fill_(1.0);
        two.get(0).get(1).narrow(0, 6, 2).copy_(&Tensor::from_slice(&[0.0f32, 1.0]));
        let f: Vec<f32> = Vec::try_from(pair_geometry(&two).get(0).get(0).get(1)).expect("a float tensor");
        let want = [1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 1.0];
        assert!(f.iter().zip(want).all(|(a, b)| (a - b).abs() < 1e-3), "{f:?}");
        // A quarter turn of the room (rotate_quarter's convention: (x, z) → (z, −x),
        // yaw + 90°) changes the world offset but none of the frame-relative features.
        let r = x.copy();
        let (px, pz) = (x.narrow(-1, 0, 1), x.narrow(-1, 2, 1));
        r.narrow(-1, 0, 1).copy_(&pz);
        r.narrow(-1, 2, 1).copy_(&(-&px));
        let (c, sn) = (x.narrow(-1, 6, 1), x.narrow(-1, 7, 1));
        r.narrow(-1, 6, 1).copy_(&(-&sn)); // cos(a + 90°)
        r.narrow(-1, 7, 1).copy_(&c); // sin(a + 90°)
        let gr = pair_geometry(&r);
        let rel = |g: &Tensor| g.narrow(-1, 3, 5);
        assert!((rel(&gr) - rel(&g)).abs().max().double_value(&[]) < 1e-4);
        assert!((gr.narrow(-1, 0, 1) - g.narrow(-1, 0, 1)).abs().max().double_value(&[]) > 0.1);
    }

    #[test]
    fn relational_starts_as_the_transformer_and_learns_from_pairs() {
        let lay = SlotLayout::new(RoomType::Bedroom);
        let (va, vb) = (nn::VarStore::new(Device::Cpu), nn::VarStore::new(Device::Cpu));
        let plain = Denoiser::new(&va.root(), lay, &DenoiserConfig::transformer());
        let rel = Denoiser::new(&vb.root(), lay, &DenoiserConfig::relational());
        let (na, nb) = (parameter_count(&va), parameter_count(&vb));
        assert!(nb > na && nb < na + na / 10, "{na} → {nb}");
        // Copy the plain network's weights into the relational one (a warm start) and
        // open every gate: with the pair terms still zero the two agree exactly.
        tch::no_grad(|| {
            for (name, mut v) in va.variables() {
                if name.contains("ada") {
                    let _ = v.normal_(0.0, 0.05);
                }
            }
            let src = va.variables();
            for (name, mut v) in vb.variables() {
                if let Some(s) = src.get(&name) {
                    v.copy_(s);
                } else {
                    assert!(name.contains("pair"), "{name}");
                }
            }
        });
        let x = random_slots(lay, 3);
        let t = Tensor::from_slice(&[0i64, 500, 999]);
        let d = (plain.forward(&x, &t, None) - rel.forward(&x, &t, None)).abs().max().double_value(&[]);
        assert!(d < 1e-5, "{d}");
        // Once the pair terms are nonzero, moving slot 0 changes slot 1's output
        // through them, and every pair parameter gets a gradient.
        tch::no_grad(|| {
            for (name, mut v) in vb.variables() {
                if name.contains("pair_bias") || name.contains("pair_values") {
                    let _ = v.normal_(0.0, 0.05);
                }
            }
        });
        let y = rel.forward(&x, &t, None);
        assert!((y - plain.forward(&x, &t, None)).abs().max().double_value(&[]) > 1e-4);
        rel.forward(&x, &t, None).square().mean(Kind::Float).backward();
        for (name, v) in vb.variables() {
            if name.contains("pair") {
                assert!(v.grad().defined() && v.grad().abs().sum(Kind::Float).double_value(&[]) > 0.0, "{name}");
            }
        }
    }

    #[test]
    fn only_the_transformer_takes_relative_geometry() {
        let cfg = crate::model::ModelConfig {
            denoiser: Some(DenoiserConfig { relative_geometry: true, ..DenoiserConfig::small() }),
            ..Default::default()
        };
        let e = cfg.denoiser_config().unwrap_err().to_string();
        assert!(e.contains("model.denoiser.relative_geometry"), "{e}");
        let cfg = crate::model::ModelConfig { preset: "relational".into(), ..Default::default() };
        assert!(cfg.denoiser_config().expect("the relational preset").relative_geometry);
    }
}
