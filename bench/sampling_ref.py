"""PyTorch-eager reference of hierrel's sampling, for the engine benchmark (issue 18).

The shipped layout model's denoiser — the transformer of `hierrel_model::transformer`
or the UNet-1D of `hierrel_model::denoiser`, sizes as
`hierrel_config::model::ModelConfig::denoiser_config_for` picks them from the card —
and the DDIM sampler of `hierrel_model::diffusion` (linear schedule, evenly respaced
steps, η, the x̄0 clamp of the card's version, the known-zero feature part of models
that leave features out of the diffusion, per-room noise streams), written from the
Rust source as a PyTorch user would: `torch.nn` modules, eager, under
`torch.inference_mode()`. Weights are read from `model.safetensors` (float16 on disk)
by its header with numpy and cast to float32, as `LayoutModel::load` does.
Unconditional ε-prediction models; raw sampling only (no guidance, no settle step).

Usage, from the repository root (the engine built: `target/release/hierrel`):

    .venv/bin/python bench/sampling_ref.py --model assets/models/bedroom-uncond --reps 15
    #   --dist 200        also compare 200 independent rooms per side
    #   --batch-reps 0    skip the batch-64 timing

It starts one `hierrel serve --threads 1 --cpu` engine, sets
`torch.set_num_threads(1)`, and in one run:

* checks that this is the engine's network and sampler: with the engine's own noise
  (room_seed → ChaCha8Rng::seed_from_u64 → Box–Muller, re-implemented here) the same
  seed must give the same rooms — DDIM-1 (one network evaluation at t = 500 on the
  same input tensor, compared through the clamped x̄0 it decodes to), then DDIM-50;
* with `--dist N`, compares N independent rooms of each side: objects per room and
  the class histogram;
* times one room (batch 1) of DDIM-50 raw sampling `--reps` times per side,
  interleaved (the engine's `seconds`: sampling of a loaded model, no process start
  or model load; the reference: the same work in this process, decoding included),
  then `--batch-reps` times a batch of `--batch` rooms.

Prints one JSON line: the checks, medians, ratios (reference / engine) and per-step ms.
"""

import argparse
import json
import math
import os
import platform
import statistics
import struct
import subprocess
import sys
import time

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

M64 = (1 << 64) - 1

# ---------------------------------------------------------------------------
# The card and the weights
# ---------------------------------------------------------------------------

# hierrel_config::denoiser::DenoiserConfig presets (the UNet fields).
PRESETS = {
    "small_v2": dict(kind="unet", part_dim=64, base=104, mults=[1, 2], blocks=1, heads=4, embed=64, groups=8,
                     full_attention=False),
    "paper": dict(kind="unet", part_dim=512, base=880, mults=[1, 1, 1, 1], blocks=2, heads=8, embed=128, groups=8,
                  full_attention=False),
}
PRESETS["small"] = dict(PRESETS["small_v2"], full_attention=True)
PRESETS["wide"] = dict(PRESETS["small"], base=160, blocks=2)
PRESETS["transformer"] = dict(kind="transformer", part_dim=64, base=128, mults=[1], blocks=6, heads=4, embed=128,
                              groups=8, full_attention=True)
PRESETS["relational"] = dict(PRESETS["transformer"], relative_geometry=True)

FEATURE_DIM = 32


def denoiser_config(card):
    """`ModelConfig::denoiser_config_for`: an explicit `denoiser`, else the preset;
    cards of version < 3 trained `small` as the linear-attention `small_v2`."""
    m = card["model"]
    if m.get("denoiser"):
        d = dict(m["denoiser"])
        d.setdefault("kind", "unet")
        d.setdefault("full_attention", False)
        d.setdefault("relative_geometry", False)
    elif card["version"] < 3 and m.get("preset", "small") == "small":
        d = dict(PRESETS["small_v2"])
    else:
        name = m.get("preset", "small")
        if name not in PRESETS:
            raise SystemExit(f"preset '{name}': expected one of {sorted(PRESETS)}")
        d = dict(PRESETS[name])
    if d.get("relative_geometry"):
        raise SystemExit("relative_geometry (the relational preset): not implemented in this reference")
    return d


def read_safetensors(path):
    """name -> float32 numpy array, from the file's own header (no safetensors package)."""
    kinds = {"F16": np.float16, "F32": np.float32, "F64": np.float64}
    with open(path, "rb") as f:
        raw = f.read()
    n = struct.unpack("<Q", raw[:8])[0]
    header = json.loads(raw[8:8 + n])
    base = 8 + n
    out = {}
    for name, t in header.items():
        if name == "__metadata__":
            continue
        lo, hi = t["data_offsets"]
        buf = raw[base + lo:base + hi]
        if t["dtype"] == "BF16":
            a = (np.frombuffer(buf, dtype="<u2").astype(np.uint32) << 16).view(np.float32)
        else:
            a = np.frombuffer(buf, dtype=np.dtype(kinds[t["dtype"]]).newbyteorder("<"))
        out[name] = a.reshape(t["shape"]).astype(np.float32)
    return out


# ---------------------------------------------------------------------------
# The network (hierrel_model::denoiser::Unet1d)
# ---------------------------------------------------------------------------


class MLP(nn.Module):
    """`mlp`: Linear, SiLU, Linear (parameters named `0` and `1` as in the var store)."""

    def __init__(self, i, h, o):
        super().__init__()
        self.add_module("0", nn.Linear(i, h))
        self.add_module("1", nn.Linear(h, o))

    def forward(self, x):
        return getattr(self, "1")(F.silu(getattr(self, "0")(x)))


class Norm(nn.GroupNorm):
    """GroupNorm over the channel axis of `[B, S, C]` (tch's default eps 1e-5)."""

    def __init__(self, groups, c):
        super().__init__(min(groups, c), c, eps=1e-5)

    def forward(self, x):
        return super().forward(x.transpose(1, 2)).transpose(1, 2)


class ResBlock(nn.Module):
    def __init__(self, i, o, cond, groups):
        super().__init__()
        self.n1 = Norm(groups, i)
        self.l1 = nn.Linear(i, o)
        self.film = nn.Linear(cond, 2 * o)
        self.n2 = Norm(groups, o)
        self.l2 = nn.Linear(o, o)
        self.skip = nn.Linear(i, o) if i != o else None

    def forward(self, x, cond):
        h = self.l1(F.silu(self.n1(x)))
        scale, shift = self.film(F.silu(cond)).chunk(2, -1)
        h = self.n2(h) * (scale + 1.0) + shift
        h = self.l2(F.silu(h))
        return h + (self.skip(x) if self.skip is not None else x)


def slot_attention(qkv, heads, linear):
    b, s, c3 = qkv.shape
    c = c3 // 3
    qkv = qkv.view(b, s, 3, heads, c // heads).permute(2, 0, 3, 1, 4)
    q, k, v = qkv[0], qkv[1], qkv[2]
    d = q.shape[-1]
    if linear:
        q = q.softmax(-1) / math.sqrt(d)
        k = k.softmax(-2)
        o = q.matmul(k.transpose(-2, -1).matmul(v))
    else:
        o = (q.matmul(k.transpose(-2, -1)) / math.sqrt(d)).softmax(-1).matmul(v)
    b, h, s, d = o.shape
    return o.permute(0, 2, 1, 3).reshape(b, s, h * d)


class Attention(nn.Module):
    def __init__(self, c, heads, groups, linear):
        super().__init__()
        self.norm = Norm(groups, c)
        self.qkv = nn.Linear(c, 3 * c)
        self.out = nn.Linear(c, c)
        self.heads = heads
        self.linear = linear

    def forward(self, x):
        return x + self.out(slot_attention(self.qkv(self.norm(x)), self.heads, self.linear))


def timestep_embedding(t, dim):
    half = dim // 2
    freqs = (torch.arange(half, dtype=torch.float32) * (-math.log(10000.0) / half)).exp()
    args = t.float().unsqueeze(-1) * freqs.unsqueeze(0)
    return torch.cat([args.sin(), args.cos()], -1)


class SlotNet(nn.Module):
    """What both denoisers share: `PartCodec` (per-part MLP encoders and decoders) and
    modules registered under the var store's names, so that the state dict is the
    weights file less `denoiser.`."""

    def build_parts(self, n_classes, part_dim, width):
        pd, nc = part_dim, n_classes + 1
        self.box_enc = MLP(8, pd, pd)
        self.class_enc = MLP(nc, pd, pd)
        self.feat_enc = MLP(FEATURE_DIM, pd, pd)
        self.box_dec = MLP(width, pd, 8)
        self.class_dec = MLP(width, pd, nc)
        self.feat_dec = MLP(width, pd, FEATURE_DIM)
        self.class_range = (8, 9 + n_classes)
        self.feature_range = (9 + n_classes, 9 + n_classes + FEATURE_DIM)

    def encode(self, x):
        (c0, c1), (f0, f1) = self.class_range, self.feature_range
        return torch.cat([self.box_enc(x[..., 0:8]), self.class_enc(x[..., c0:c1]), self.feat_enc(x[..., f0:f1])], -1)

    def decode(self, h):
        return torch.cat([self.box_dec(h), self.class_dec(h), self.feat_dec(h)], -1)

    def add(self, name, module):
        self.add_module(name, module)
        return module

    def load_card_weights(self, tensors, prefix="denoiser."):
        """The var store's tensors `denoiser.<path>`, every one used, every parameter
        set, shapes equal (`load_state_dict(strict=True)`)."""
        state = {k[len(prefix):]: torch.from_numpy(v) for k, v in tensors.items() if k.startswith(prefix)}
        others = sorted(k for k in tensors if not k.startswith(prefix))
        if others:
            raise SystemExit(f"weights: tensors outside the denoiser {others} (a floor model?)")
        self.load_state_dict(state, strict=True)


class Unet1d(SlotNet):
    def __init__(self, n_classes, slots, cfg):
        super().__init__()
        pd, e, g = cfg["part_dim"], cfg["embed"], cfg["groups"]
        cond = 2 * e
        linear = not cfg["full_attention"]
        chans = [m * cfg["base"] for m in cfg["mults"]]
        self.embed = e
        self.build_parts(n_classes, pd, chans[0])
        self.slot_emb = nn.Parameter(torch.zeros(slots, e))
        self.time_mlp = MLP(e, 4 * e, e)
        self.inp = nn.Linear(3 * pd, chans[0])
        c_in, skips = chans[0], []
        self.down = []
        for lv, c in enumerate(chans):
            blocks = []
            for k in range(cfg["blocks"]):
                blocks.append(self.add(f"down{lv}_{k}", ResBlock(c_in if k == 0 else c, c, cond, g)))
            self.down.append((blocks, self.add(f"down{lv}_attn", Attention(c, cfg["heads"], g, linear))))
            skips.append(c)
            c_in = c
        cm = chans[-1]
        self.mid1 = ResBlock(cm, cm, cond, g)
        self.mid_attn = Attention(cm, cfg["heads"], g, False)
        self.mid2 = ResBlock(cm, cm, cond, g)
        self.up = []
        c_cur = cm
        for lv in reversed(range(len(chans))):
            c = chans[lv]
            blocks = []
            for k in range(cfg["blocks"]):
                blocks.append(self.add(f"up{lv}_{k}", ResBlock(c_cur + skips[lv] if k == 0 else c, c, cond, g)))
            self.up.append((blocks, self.add(f"up{lv}_attn", Attention(c, cfg["heads"], g, linear))))
            c_cur = c
        self.out_norm = Norm(g, chans[0])

    def forward(self, x, t):
        b, s, _ = x.shape
        h = self.encode(x)
        temb = self.time_mlp(timestep_embedding(t, self.embed)).unsqueeze(1).expand(b, s, self.embed)
        semb = self.slot_emb[:s].unsqueeze(0).expand(b, s, self.embed)
        cond = torch.cat([temb, semb], -1)
        h = self.inp(h)
        skips = []
        for blocks, attn in self.down:
            for blk in blocks:
                h = blk(h, cond)
            h = attn(h)
            skips.append(h)
        h = self.mid2(self.mid_attn(self.mid1(h, cond)), cond)
        for blocks, attn in self.up:
            h = torch.cat([h, skips.pop()], -1)
            for blk in blocks:
                h = blk(h, cond)
            h = attn(h)
        h = F.silu(self.out_norm(h))
        return self.decode(h)


# ---------------------------------------------------------------------------
# The network (hierrel_model::transformer::SetTransformer, without pair terms)
# ---------------------------------------------------------------------------


def layer_norm(x):
    """LayerNorm over the last axis, no affine (adaLN supplies it), eps 1e-6."""
    return F.layer_norm(x, (x.shape[-1],), eps=1e-6)


def modulate(x, shift, scale):
    return x * (scale.unsqueeze(1) + 1.0) + shift.unsqueeze(1)


class Layer(nn.Module):
    def __init__(self, width, cond, heads):
        super().__init__()
        self.ada = nn.Linear(cond, 6 * width)
        self.qkv = nn.Linear(width, 3 * width)
        self.proj = nn.Linear(width, width)
        self.fc1 = nn.Linear(width, 4 * width)
        self.fc2 = nn.Linear(4 * width, width)
        self.heads = heads

    def forward(self, x, c):
        m = self.ada(F.silu(c)).chunk(6, -1)
        h = modulate(layer_norm(x), m[0], m[1])
        att = slot_attention(self.qkv(h), self.heads, False)
        x = x + self.proj(att) * m[2].unsqueeze(1)
        h = modulate(layer_norm(x), m[3], m[4])
        f = self.fc2(F.gelu(self.fc1(h), approximate="tanh"))
        return x + f * m[5].unsqueeze(1)


class SetTransformer(SlotNet):
    def __init__(self, n_classes, slots, cfg):
        super().__init__()
        w, e, pd = cfg["base"], cfg["embed"], cfg["part_dim"]
        self.build_parts(n_classes, pd, w)
        self.inp = nn.Linear(3 * pd, w)
        self.slot_emb = nn.Parameter(torch.zeros(slots, w))
        self.time_mlp = MLP(e, 4 * e, e)
        self.cond = nn.Linear(e, w)
        self.layers = [self.add(f"layer{k}", Layer(w, w, cfg["heads"])) for k in range(max(1, cfg["blocks"]))]
        self.out_ada = nn.Linear(w, 2 * w)
        self.embed = e

    def forward(self, x, t):
        s = x.shape[1]
        c = self.cond(self.time_mlp(timestep_embedding(t, self.embed)))
        h = self.inp(self.encode(x)) + self.slot_emb[:s].unsqueeze(0)
        for layer in self.layers:
            h = layer(h, c)
        m = self.out_ada(F.silu(c)).chunk(2, -1)
        return self.decode(modulate(layer_norm(h), m[0], m[1]))


# ---------------------------------------------------------------------------
# Schedule and DDIM (hierrel_model::diffusion)
# ---------------------------------------------------------------------------


def linear_alphas_cumprod(steps, beta_start=1e-4, beta_end=0.02):
    acc, out = 1.0, []
    for i in range(steps):
        beta = beta_start if steps == 1 else beta_start + (beta_end - beta_start) * i / (steps - 1)
        acc *= 1.0 - beta
        out.append(acc)
    return out


def ddim_timesteps(n, k):
    k = max(1, min(k, n))
    ts = []
    for i in range(k):
        t = min(int((i + 0.5) * n / k), n - 1)
        if not ts or ts[-1] != t:
            ts.append(t)
    return ts[::-1]


# --- the engine's noise: room_seed -> ChaCha8Rng::seed_from_u64 -> Box–Muller ---


def splitmix64(x):
    z = (x + 0x9E3779B97F4A7C15) & M64
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & M64
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & M64
    return z ^ (z >> 31)


def room_seed(seed, index):
    return splitmix64((splitmix64(seed) + index) & M64)


def pcg32_key(state):
    """rand_core 0.6 `SeedableRng::seed_from_u64`: 8 PCG32 outputs as the 32-byte key."""
    words = []
    for _ in range(8):
        state = (state * 6364136223846793005 + 11634580027462260723) & M64
        xorshifted = (((state >> 18) ^ state) >> 27) & 0xFFFFFFFF
        rot = state >> 59
        words.append(((xorshifted >> rot) | (xorshifted << ((32 - rot) & 31))) & 0xFFFFFFFF)
    return words


def chacha_blocks(key, n_blocks, double_rounds=4):
    """Keystream words of blocks 0..n_blocks (64-bit counter, nonce 0), `[n_blocks*16]` u32."""
    ctr = np.arange(n_blocks, dtype=np.uint64)
    init = [np.full(n_blocks, w, dtype=np.uint32) for w in (0x61707865, 0x3320646E, 0x79622D32, 0x6B206574)]
    init += [np.full(n_blocks, w, dtype=np.uint32) for w in key]
    init += [(ctr & 0xFFFFFFFF).astype(np.uint32), (ctr >> np.uint64(32)).astype(np.uint32),
             np.zeros(n_blocks, np.uint32), np.zeros(n_blocks, np.uint32)]
    x = [w.copy() for w in init]

    def rotl(v, r):
        return (v << np.uint32(r)) | (v >> np.uint32(32 - r))

    def qr(a, b, c, d):
        x[a] += x[b]; x[d] = rotl(x[d] ^ x[a], 16)  # noqa: E702
        x[c] += x[d]; x[b] = rotl(x[b] ^ x[c], 12)  # noqa: E702
        x[a] += x[b]; x[d] = rotl(x[d] ^ x[a], 8)  # noqa: E702
        x[c] += x[d]; x[b] = rotl(x[b] ^ x[c], 7)  # noqa: E702

    for _ in range(double_rounds):
        qr(0, 4, 8, 12); qr(1, 5, 9, 13); qr(2, 6, 10, 14); qr(3, 7, 11, 15)  # noqa: E702
        qr(0, 5, 10, 15); qr(1, 6, 11, 12); qr(2, 7, 8, 13); qr(3, 4, 9, 14)  # noqa: E702
    return np.stack([x[i] + init[i] for i in range(16)], axis=1).reshape(-1)


def chacha20_selftest():
    # rand_chacha's test vector (IETF draft, all-zero key): ChaCha20, first words.
    w = chacha_blocks([0] * 8, 1, double_rounds=10)
    assert int(w[0]) == 0xADE0B876 and int(w[15]) == 0x8665EEB2, "ChaCha self-test failed"


def engine_noise(seed, room, n_values):
    """The first `n_values` standard normals of room `room` of a request with `seed`,
    as `NoiseSource::randn` draws them (f32 of f64 Box–Muller, pairs (r·cos, r·sin))."""
    n_pairs = (n_values + 1) // 2
    n_words = 4 * n_pairs  # two u64 per pair
    n_blocks = -(-n_words // 16)
    w = chacha_blocks(pcg32_key(room_seed(seed, room)), n_blocks)[:n_words].astype(np.uint64)
    u = w[0::2] | (w[1::2] << np.uint64(32))
    f = (u >> np.uint64(11)).astype(np.float64) * (1.0 / (1 << 53))
    u1, u2 = np.maximum(f[0::2], 1e-300), f[1::2]
    r = np.sqrt(-2.0 * np.log(u1))
    a = 2.0 * math.pi * u2
    out = np.empty(2 * n_pairs, np.float64)
    out[0::2], out[1::2] = r * np.cos(a), r * np.sin(a)
    return out[:n_values].astype(np.float32)


class EngineNoise:
    """Per-row streams as `RowNoise`: call `i` gives every row its next `[1, S, D]` block."""

    def __init__(self, seed, first, b, s, d, calls):
        per = s * d
        self.rows = [engine_noise(seed, first + i, per * calls).reshape(calls, 1, s, d) for i in range(b)]
        self.k = 0

    def __call__(self):
        out = torch.from_numpy(np.concatenate([r[self.k] for r in self.rows], 0))
        self.k += 1
        return out


class TorchNoise:
    """torch.randn from a seeded generator: what eager PyTorch code would use."""

    def __init__(self, seed, shape):
        self.g = torch.Generator().manual_seed(seed)
        self.shape = shape

    def __call__(self):
        return torch.randn(self.shape, generator=self.g)


class Reference:
    def __init__(self, model_dir):
        with open(os.path.join(model_dir, "model.json")) as f:
            self.card = json.load(f)
        c = self.card
        if c["model"].get("floor_conditioned"):
            raise SystemExit("this reference implements unconditional models only")
        if c["model"].get("prediction", "epsilon") != "epsilon":
            raise SystemExit("this reference implements ε-prediction only")
        self.cfg = denoiser_config(c)
        self.slots, self.dim = c["slots"], c["dim"]
        self.classes = c["classes"]
        self.x0_clip = 1.0 if c["version"] >= 3 else 3.0  # Encoding::of_version
        net = Unet1d if self.cfg["kind"] == "unet" else SetTransformer
        self.net = net(len(self.classes), self.slots, self.cfg)
        self.net.load_card_weights(read_safetensors(os.path.join(model_dir, "model.safetensors")))
        self.net.eval()
        self.parameters = sum(p.numel() for p in self.net.parameters())
        self.ab64 = linear_alphas_cumprod(c["model"].get("diffusion_steps", 1000))
        self.ab32 = torch.tensor(self.ab64, dtype=torch.float64).float()
        self.bounds = c["bounds"]
        # `with_fixed_features`: a model that leaves the feature out of the diffusion
        # samples with the feature part of every slot known and zero (inpainting).
        self.fixed_features = not c["model"].get("diffuse_features", True)
        self.known_mask = torch.zeros(1, self.slots, self.dim)
        self.known_mask[..., 9 + len(self.classes):] = 1.0
        self.known_values = torch.zeros(1, self.slots, self.dim)

    def noise_calls(self, steps):
        """Draws per room: the start, one per step, and one more per step with known values."""
        return 1 + len(ddim_timesteps(len(self.ab64), steps)) * (2 if self.fixed_features else 1)

    def alpha_bar(self, t):
        return 1.0 if t < 0 else self.ab64[min(t, len(self.ab64) - 1)]

    def sample(self, b, steps, eta, noise):
        """`sample_guided` without guidance (known values only for fixed features), DDIM `step`."""
        with torch.inference_mode():
            ts = ddim_timesteps(len(self.ab64), steps)
            kv, km = self.known_values, self.known_mask
            x = noise()
            for k, t in enumerate(ts):
                t_prev = ts[k + 1] if k + 1 < len(ts) else -1
                tt = torch.full((b,), t, dtype=torch.int64)
                ab_t = self.ab32.index_select(0, tt).view(-1, 1, 1)
                if self.fixed_features:
                    noised = kv * ab_t.sqrt() + noise() * (1.0 - ab_t).sqrt()
                    x = x * (1.0 - km) + noised * km
                out = self.net(x, tt)
                x0 = ((x - out * (1.0 - ab_t).sqrt()) / ab_t.sqrt()).clamp(-self.x0_clip, self.x0_clip)
                eps = out
                z = noise()
                ab, ab_prev = self.alpha_bar(t), self.alpha_bar(t_prev)
                sigma = eta * math.sqrt(max((1.0 - ab_prev) / (1.0 - ab) * (1.0 - ab / ab_prev), 0.0))
                d = math.sqrt(max(1.0 - ab_prev - sigma * sigma, 0.0))
                x = x0 * math.sqrt(ab_prev) + eps * d
                if sigma > 0.0 and t_prev >= 0:
                    x = x + z * sigma
            if self.fixed_features:
                x = x * (1.0 - km) + kv * km
            return x

    def decode(self, x):
        """`SlotLayout::decode` of every room of `[B, S, D]`: lists of object dicts."""
        a = x.numpy().astype(np.float32)
        tb, sb = (np.asarray(self.bounds[k], np.float32) for k in ("translations", "sizes"))
        fb = np.asarray(self.bounds["features"], np.float32)
        n = len(self.classes)

        def from_unit(v, lo, hi):
            return (v + np.float32(1.0)) * np.float32(0.5) * (hi - lo) + lo

        rooms = []
        for room in a:
            objs = []
            for slot in room:
                best = int(np.argmax(slot[8:9 + n]))
                if best >= n:
                    continue
                objs.append({
                    "class": self.classes[best],
                    "position": from_unit(slot[0:3], tb[0:3], tb[3:6]).tolist(),
                    "size": np.maximum(from_unit(slot[3:6], sb[0:3], sb[3:6]), np.float32(1e-3)).tolist(),
                    "yaw": float(np.arctan2(slot[7], slot[6])),
                    "feature": from_unit(slot[9 + n:9 + n + FEATURE_DIM], fb[0], fb[1]).tolist(),
                })
            rooms.append(objs)
        return rooms

    def generate(self, count, seed, steps=50, eta=1.0, noise="torch", batch=64):
        rooms, start = [], 0
        while start < count:
            b = min(batch, count - start)
            n_calls = self.noise_calls(steps)
            src = (EngineNoise(seed, start, b, self.slots, self.dim, n_calls) if noise == "engine"
                   else TorchNoise(seed * 1000003 + start, (b, self.slots, self.dim)))
            rooms += self.decode(self.sample(b, steps, eta, src))
            start += b
        return rooms


# ---------------------------------------------------------------------------
# The engine (`hierrel serve`)
# ---------------------------------------------------------------------------


class Engine:
    def __init__(self, binary, threads):
        env = dict(os.environ, OMP_NUM_THREADS=str(threads), MKL_NUM_THREADS=str(threads))
        self.p = subprocess.Popen([binary, "serve", "--threads", str(threads), "--cpu"], stdin=subprocess.PIPE,
                                  stdout=subprocess.PIPE, text=True, env=env, bufsize=1)
        self.next_id = 0

    def generate(self, model, count, seed, steps=50, eta=1.0, batch=64):
        self.next_id += 1
        req = {"model": model, "count": count, "seed": seed, "steps": steps, "eta": eta, "batch": batch,
               "guidance": {"mode": "none"}, "render": False}
        t0 = time.perf_counter()
        self.p.stdin.write(json.dumps({"id": self.next_id, "op": "generate", "request": req}) + "\n")
        self.p.stdin.flush()
        while True:
            line = self.p.stdout.readline()
            if not line:
                raise SystemExit("hierrel serve exited")
            a = json.loads(line)
            if a.get("id") == self.next_id and a["type"] in ("result", "error"):
                break
        wall = time.perf_counter() - t0
        if a["type"] == "error":
            raise SystemExit(f"engine: {a['message']}")
        if a.get("settle") is not None:
            raise SystemExit("engine ran the settle step: not raw sampling")
        return a["rooms"], a["seconds"], wall

    def close(self):
        self.p.stdin.write(json.dumps({"id": 0, "op": "shutdown"}) + "\n")
        self.p.stdin.flush()
        self.p.wait(timeout=30)


# ---------------------------------------------------------------------------
# Checks and timing
# ---------------------------------------------------------------------------


def compare_rooms(eng_rooms, ref_rooms, features=True):
    """Same objects in the same slots: counts, classes, and the largest differences
    (features only where they are sampled: else the engine retrieves them by class)."""
    same_count = same_classes = 0
    dpos = dsize = dyaw = dfeat = 0.0
    for e, r in zip(eng_rooms, ref_rooms):
        eo = e["objects"]
        if len(eo) != len(r):
            continue
        same_count += 1
        if [o["class"] for o in eo] != [o["class"] for o in r]:
            continue
        same_classes += 1
        for a, b in zip(eo, r):
            dpos = max(dpos, max(abs(u - v) for u, v in zip(a["position"], b["position"])))
            dsize = max(dsize, max(abs(u - v) for u, v in zip(a["size"], b["size"])))
            dy = abs((a["yaw"] - b["yaw"] + math.pi) % (2 * math.pi) - math.pi)
            dyaw = max(dyaw, dy)
            if features:
                dfeat = max(dfeat, max(abs(u - v) for u, v in zip(a["feature"], b["feature"])))
    return {"rooms": len(ref_rooms), "same_object_count": same_count, "same_classes": same_classes,
            "max_abs_position_m": dpos, "max_abs_size_m": dsize, "max_abs_yaw_rad": dyaw,
            "max_abs_feature": dfeat if features else None}


def histogram(rooms, classes, key):
    h = dict.fromkeys(classes, 0)
    for r in rooms:
        for o in key(r):
            h[o["class"]] += 1
    return [h[c] for c in classes]


def distribution(eng_rooms, ref_rooms, classes):
    he = histogram(eng_rooms, classes, lambda r: r["objects"])
    hr = histogram(ref_rooms, classes, lambda r: r)
    ne = [len(r["objects"]) for r in eng_rooms]
    nr = [len(r) for r in ref_rooms]
    return {"rooms": len(ref_rooms),
            "objects_per_room_engine": statistics.mean(ne), "objects_per_room_reference": statistics.mean(nr),
            "class_histogram_correlation": float(np.corrcoef(he, hr)[0, 1]),
            "class_histogram_engine": dict(zip(classes, he)), "class_histogram_reference": dict(zip(classes, hr))}


def cpu_name():
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor()


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--model", default="assets/models/bedroom-uncond")
    ap.add_argument("--bin", default="target/release/hierrel")
    ap.add_argument("--reps", type=int, default=15, help="timed rounds of one room (batch 1)")
    ap.add_argument("--batch", type=int, default=64)
    ap.add_argument("--batch-reps", type=int, default=3, help="timed rounds of one batch of --batch rooms (0: skip)")
    ap.add_argument("--steps", type=int, default=50)
    ap.add_argument("--eta", type=float, default=1.0)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--check", type=int, default=8, help="rooms of the same-noise check (0: skip)")
    ap.add_argument("--dist", type=int, default=0, help="rooms per side of the distribution check (0: skip)")
    ap.add_argument("--noise", choices=["torch", "engine"], default="torch",
                    help="the reference's noise while timed: torch.randn, or the engine's streams (precomputed)")
    args = ap.parse_args()

    torch.set_num_threads(args.threads)
    torch.set_num_interop_threads(args.threads)
    chacha20_selftest()
    model = os.path.abspath(args.model)
    load0 = os.getloadavg()
    ref = Reference(model)
    eng = Engine(args.bin, args.threads)
    res = {"bench": "sampling_ref", "model": ref.card["name"], "card_version": ref.card["version"],
           "card_step": ref.card.get("step"), "diffuse_features": not ref.fixed_features,
           "denoiser": ref.cfg, "parameters": ref.parameters, "sampler": f"DDIM-{args.steps}", "eta": args.eta,
           "threads": args.threads, "torch": torch.__version__, "python": platform.python_version(),
           "cpu": cpu_name(), "nproc": os.cpu_count(), "reference_noise_timed": args.noise}

    # 1. Same network, same sampler: the engine's noise, the same seeds.
    if args.check:
        checks = {}
        for steps in (1, args.steps):
            er, _, _ = eng.generate(model, args.check, seed=11, steps=steps, eta=args.eta)
            rr = ref.generate(args.check, seed=11, steps=steps, eta=args.eta, noise="engine")
            checks[f"ddim{steps}"] = compare_rooms(er, rr, features=not ref.fixed_features)
        res["same_noise_check"] = checks
    if args.dist:
        er, _, _ = eng.generate(model, args.dist, seed=123, steps=args.steps, eta=args.eta)
        rr = ref.generate(args.dist, seed=4567, steps=args.steps, eta=args.eta, noise="torch")
        res["distribution_check"] = distribution(er, rr, ref.classes)

    # 2. Timing, interleaved. Two warm-up rounds each (model load, allocator, caches).
    def ref_once(b, seed):
        n_calls = ref.noise_calls(args.steps)
        src = (EngineNoise(seed, 0, b, ref.slots, ref.dim, n_calls) if args.noise == "engine"
               else TorchNoise(seed, (b, ref.slots, ref.dim)))
        t0 = time.perf_counter()
        ref.decode(ref.sample(b, args.steps, args.eta, src))
        return time.perf_counter() - t0

    def run(b, reps):
        e_s, e_wall, r_s = [], [], []
        for i in range(reps + 2):
            # Alternate which side goes first, so neither always follows the other.
            if i % 2:
                r = ref_once(b, 1000 + i)
            _, s, w = eng.generate(model, b, seed=1000 + i, steps=args.steps, eta=args.eta, batch=b)
            if not i % 2:
                r = ref_once(b, 1000 + i)
            if i >= 2:
                e_s.append(s)
                e_wall.append(w)
                r_s.append(r)
        em, rm = statistics.median(e_s), statistics.median(r_s)
        n = len(ddim_timesteps(len(ref.ab64), args.steps))
        return {"batch": b, "reps": reps, "engine_median_s": em, "reference_median_s": rm,
                "reference_over_engine": rm / em,
                "paired_ratio_median": statistics.median(r / e for r, e in zip(r_s, e_s)),
                "engine_ms_per_step": 1000 * em / n,
                "reference_ms_per_step": 1000 * rm / n, "engine_roundtrip_median_s": statistics.median(e_wall),
                "engine_runs_s": [round(v, 4) for v in e_s], "reference_runs_s": [round(v, 4) for v in r_s]}

    res["batch1"] = run(1, args.reps)
    if args.batch_reps and args.batch > 1:
        res[f"batch{args.batch}"] = run(args.batch, args.batch_reps)
    eng.close()
    res["loadavg_before"] = [round(v, 2) for v in load0]
    res["loadavg_after"] = [round(v, 2) for v in os.getloadavg()]
    print(json.dumps(res))


if __name__ == "__main__":
    sys.exit(main())
