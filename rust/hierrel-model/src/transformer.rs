//! The transformer denoiser over the object set (DiT-style, as MiDiffusion's and
//! InstructScene's): each slot is a token (its part embeddings, a learned slot
//! embedding and, for floor models, the slot's floor context); every layer is full
//! multi-head self-attention across the slots and an MLP, each behind a LayerNorm
//! whose shift and scale, and a gate on its output, come from the time embedding
//! (plus the floor's global vector) — adaLN-zero: the gates start at zero, so every
//! layer starts as the identity.

use crate::denoiser::{mlp, slot_attention, timestep_embedding, Context, DenoiserConfig, PartCodec};
use hierrel_data::dataset::SlotLayout;
use tch::nn::{self, Module};
use tch::Tensor;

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

struct Layer {
    ada: nn::Linear,
    qkv: nn::Linear,
    proj: nn::Linear,
    fc1: nn::Linear,
    fc2: nn::Linear,
    heads: i64,
}

impl Layer {
    fn new(p: nn::Path, width: i64, cond: i64, heads: i64) -> Self {
        Self {
            ada: zero_linear(&p / "ada", cond, 6 * width),
            qkv: nn::linear(&p / "qkv", width, 3 * width, Default::default()),
            proj: nn::linear(&p / "proj", width, width, Default::default()),
            fc1: nn::linear(&p / "fc1", width, 4 * width, Default::default()),
            fc2: nn::linear(&p / "fc2", 4 * width, width, Default::default()),
            heads,
        }
    }

    fn forward(&self, x: &Tensor, c: &Tensor) -> Tensor {
        let m = self.ada.forward(&c.silu()).chunk(6, -1);
        let h = modulate(&layer_norm(x), &m[0], &m[1]);
        let a = self.proj.forward(&slot_attention(&self.qkv.forward(&h), self.heads, false));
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
    out_ada: nn::Linear,
    embed: i64,
    width: i64,
}

impl SetTransformer {
    pub fn new(p: &nn::Path, layout: SlotLayout, cfg: &DenoiserConfig) -> Self {
        let (w, e) = (cfg.base, cfg.embed);
        Self {
            parts: PartCodec::new(p, layout, cfg.part_dim, w),
            inp: nn::linear(p / "inp", 3 * cfg.part_dim, w, Default::default()),
            slot_emb: p.randn("slot_emb", &[layout.slots as i64, w], 0.0, 0.02),
            time_mlp: mlp(p / "time_mlp", e, 4 * e, e),
            cond: nn::linear(p / "cond", e, w, Default::default()),
            layers: (0..cfg.blocks.max(1)).map(|l| Layer::new(p / format!("layer{l}"), w, w, cfg.heads)).collect(),
            out_ada: zero_linear(p / "out_ada", w, 2 * w),
            embed: e,
            width: w,
        }
    }

    /// Widths of the [`Context`] parts: (global, per slot).
    pub fn context_dims(&self) -> (i64, i64) {
        (self.embed, self.width)
    }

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
        for layer in &self.layers {
            h = layer.forward(&h, &c);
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
}
