"""Exports the FID Inception-v3 (pool3, 2048-d) as a TorchScript file that
`hierrel eval --backbone torchscript:FILE[@SIZE]` runs, so FID/KID use the features and
the input protocol of published numbers. Two protocols, by the network file you bring
(this script never downloads anything):

clean-fid (`--cleanfid-model`): what DiffuScene's and PhyScene's tables use
(`cleanfid.fid.compute_fid(real_dir, fake_dir)`, mode "clean"). The network is the
file clean-fid downloads, NVlabs' TorchScript port `inception-2015-12-05.pt` (clean-fid
keeps it in /tmp); the module does clean-fid's preprocessing inside: the 8-bit image as
floats in [0, 255], bicubic resize to 299² as PIL does it (`F.interpolate(...,
mode="bicubic", antialias=True)`, PIL's a = -0.5 kernel; clean-fid resizes each channel
as a float PIL image), clipped to [0, 255], then (x - 128) / 128 into the network's
`layers`, as clean-fid's `InceptionV3W`. hierrel must hand it the renders unresized,
so give their side (256 for the FID renders) as SIZE; the module refuses other sizes.

    python scripts/export_inception.py --cleanfid-model /tmp/inception-2015-12-05.pt --out inception-cleanfid.pt
    hierrel eval ... --backbone torchscript:inception-cleanfid.pt@256

pytorch-fid (`--weights`): pytorch-fid's own `InceptionV3([3], resize_input=True,
normalize_input=True, use_fid_inception=True)`, built by its code (`fid_inception_v3`,
the FIDInceptionA/C/E_1/E_2 blocks) with its weights downloader replaced by the local
`pt_inception-2015-12-05-6726825d.pth`, loaded with `load_state_dict` as pytorch-fid
does. It takes `[N, 3, H, W]` in [0, 1] (the 8-bit image / 255, as `ToTensor` gives
pytorch-fid) and does pytorch-fid's protocol inside: bilinear resize to 299²
(`align_corners=False`, no antialias), then 2x - 1. hierrel resizes its renders to SIZE
(299 by default) with the same bilinear resize first, so use 299 (or the render side):

    python scripts/export_inception.py --weights pt_inception-2015-12-05-6726825d.pth --out inception.pt
    hierrel eval ... --backbone torchscript:inception.pt

Both return `[N, 2048]`. `--random-init` builds pytorch-fid's network without any
weights file, for tests: the torchvision initialisation pytorch-fid leaves
(`init_weights=False`) shrinks pool3 to ~1e-8, so the convolutions are redrawn
He-normal and the BatchNorm affine terms and running statistics drawn near (1, 0, 0, 1)
from `--seed`, keeping the features O(1) and different per image. `--save-weights`
writes that state dict in the layout of the published .pth (for `--weights` and for
pytorch-fid itself); `--out` is then optional.
"""

import argparse
import hashlib
import sys
from pathlib import Path

import torch
import torch.nn.functional as F

# The published pytorch-fid file's name carries the first digits of its SHA-256 (torch.hub's naming).
PUBLISHED_SHA256_PREFIX = "6726825d"


def _patched_build(state_for):
    """pytorch-fid's `InceptionV3` (FID variant, pool3) with its weights download
    replaced by `state_for(inception3)`, which returns the state dict to load into the
    patched torchvision Inception3 (pytorch-fid then calls `load_state_dict` on it)."""
    import pytorch_fid.inception as fid_inception

    built = []
    orig_build, orig_load = fid_inception._inception_v3, fid_inception.load_state_dict_from_url

    def record(*args, **kw):
        net = orig_build(*args, **kw)
        built.append(net)
        return net

    def no_download(url, *args, **kw):
        # fid_inception_v3() has built and patched the Inception3 by now.
        return state_for(built[-1])

    fid_inception._inception_v3, fid_inception.load_state_dict_from_url = record, no_download
    try:
        net = fid_inception.InceptionV3([fid_inception.InceptionV3.BLOCK_INDEX_BY_DIM[2048]], resize_input=True,
                                        normalize_input=True, use_fid_inception=True)
    finally:
        fid_inception._inception_v3, fid_inception.load_state_dict_from_url = orig_build, orig_load
    return net.eval(), built[-1]


def build_from_weights(path):
    """pytorch-fid's FID Inception with the weights file `path` (the published
    `pt_inception-2015-12-05-6726825d.pth`, or one written by `--save-weights`)."""
    state = torch.load(path, map_location="cpu", weights_only=True)
    net, _ = _patched_build(lambda inception: state)
    return net


def build_random(seed):
    """pytorch-fid's FID Inception with seeded random weights (see the module doc);
    returns the network and the state dict of its Inception3 (the weights-file layout)."""
    torch.manual_seed(seed)  # torchvision's own init (the unused fc layer included)
    g = torch.Generator().manual_seed(seed)

    def draw(inception):
        for m in inception.modules():
            if isinstance(m, torch.nn.Conv2d):
                fan_in = m.weight[0].numel()
                m.weight.data = torch.randn(m.weight.shape, generator=g) * (2.0 / fan_in) ** 0.5
            elif isinstance(m, torch.nn.BatchNorm2d):
                n = m.num_features
                m.weight.data = 0.5 + torch.rand(n, generator=g)
                m.bias.data = 0.1 * torch.randn(n, generator=g)
                m.running_mean.data = 0.1 * torch.randn(n, generator=g)
                m.running_var.data = 0.5 + torch.rand(n, generator=g)
        return inception.state_dict()

    net, inception = _patched_build(draw)
    return net, inception.state_dict()


class Pool3(torch.nn.Module):
    """pytorch-fid protocol: `[N, 3, H, W]` in [0, 1] → `[N, 2048]`, pytorch-fid's forward
    (resize and 2x - 1 inside) with its one output block squeezed as `get_activations` does."""

    def __init__(self, inner):
        super().__init__()
        self.inner = inner

    def forward(self, x):
        return self.inner(x)[0].flatten(1)


class CleanFID(torch.nn.Module):
    """clean-fid protocol ("clean" mode): `[N, 3, size, size]` in [0, 1] → `[N, 2048]`."""

    def __init__(self, layers, size: int):
        super().__init__()
        self.layers = layers
        self.size = size

    def forward(self, x):
        if x.shape[2] != self.size or x.shape[3] != self.size:
            raise RuntimeError(f"clean-fid Inception: expected the {self.size}x{self.size} renders unresized "
                               f"(torchscript:FILE@{self.size}), got {x.shape[2]}x{x.shape[3]}")
        # clean-fid: PIL bicubic of the 8-bit image as floats, clipped; InceptionV3W: (x - 128) / 128.
        x = F.interpolate(x * 255, size=[299, 299], mode="bicubic", align_corners=False, antialias=True)
        x = x.clamp(0, 255)
        return self.layers((x - 128) / 128).flatten(1)


def sha256(path):
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def export_pytorch_fid(net, out):
    model = Pool3(net).eval()
    # torch.jit.trace's own check reruns both; ours below also varies batch and size.
    traced = torch.jit.trace(model, torch.rand(1, 3, 299, 299), check_trace=False)
    # The trace must not have baked in the example's batch or input size.
    x = torch.rand(2, 3, 256, 256, generator=torch.Generator().manual_seed(1))
    want, got = model(x), traced(x)
    assert got.shape == (2, 2048), got.shape
    err = (got - want).abs().max().item()
    assert err <= 1e-4 * max(1.0, want.abs().max().item()), f"traced module differs from pytorch-fid's by {err}"
    traced.save(out)


def export_cleanfid(path, size, out):
    base = torch.jit.load(path, map_location="cpu").eval()
    if not hasattr(base, "layers"):
        raise SystemExit(f"export_inception: {path} has no `layers`: not clean-fid's inception-2015-12-05.pt")
    module = torch.jit.script(CleanFID(base.layers, size).eval())
    got = module(torch.rand(2, 3, size, size, generator=torch.Generator().manual_seed(1)))
    assert got.shape == (2, 2048), got.shape
    module.save(out)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--cleanfid-model", help="clean-fid's inception-2015-12-05.pt (the clean-fid protocol)")
    src.add_argument("--weights", help="pytorch-fid's pt_inception-2015-12-05-6726825d.pth (the pytorch-fid protocol)")
    src.add_argument("--random-init", action="store_true",
                     help="pytorch-fid's network at seeded random init (tests; no file needed)")
    p.add_argument("--image-size", type=int, default=256,
                   help="with --cleanfid-model: the side of the renders hierrel hands it (default 256)")
    p.add_argument("--seed", type=int, default=0, help="with --random-init")
    p.add_argument("--save-weights", help="with --random-init: also write the drawn weights as a .pth file")
    p.add_argument("--out", help="the TorchScript file to write (optional only with --save-weights)")
    a = p.parse_args()
    if a.save_weights and not a.random_init:
        p.error("--save-weights goes with --random-init")
    if not a.out and not a.save_weights:
        p.error("--out is required")
    torch.set_grad_enabled(False)
    if a.out:
        Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    if a.cleanfid_model:
        export_cleanfid(a.cleanfid_model, a.image_size, a.out)
        print(f"export_inception: clean-fid protocol, {a.cleanfid_model} -> {a.out} ([N, 3, {a.image_size}, "
              f"{a.image_size}] in [0, 1] -> [N, 2048]; use torchscript:{a.out}@{a.image_size})")
        return
    if a.random_init:
        net, state = build_random(a.seed)
        what = f"random init (seed {a.seed})"
        if a.save_weights:
            torch.save(state, a.save_weights)
            what += f", weights saved to {a.save_weights}"
        if not a.out:
            print(f"export_inception: pytorch-fid FID Inception-v3, {what}")
            return
    else:
        digest = sha256(a.weights)
        if not digest.startswith(PUBLISHED_SHA256_PREFIX):
            print(f"export_inception: warning: {a.weights} has SHA-256 {digest[:16]}..., not the published "
                  f"pt_inception-2015-12-05-{PUBLISHED_SHA256_PREFIX}.pth: FIDs will not be comparable with "
                  "published tables", file=sys.stderr)
        net = build_from_weights(a.weights)
        what = f"{a.weights} (sha256 {digest[:16]}...)"
    export_pytorch_fid(net, a.out)
    print(f"export_inception: pytorch-fid protocol, {what} -> {a.out} ([N, 3, H, W] in [0, 1] -> [N, 2048]; "
          f"resize to 299 and 2x - 1 inside; use torchscript:{a.out})")


if __name__ == "__main__":
    main()
