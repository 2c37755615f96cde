"""Traces pytorch-fid's FID Inception-v3 (pool3, 2048-d) into a TorchScript file that
`hierrel eval --backbone torchscript:FILE` runs, so FID/KID use the features of
published numbers (pytorch-fid / clean-fid's Inception weights).

    pip install pytorch-fid            # brings torchvision
    # the public weights: https://github.com/mseitzer/pytorch-fid/releases/download/
    #   fid_weights/pt_inception-2015-12-05-6726825d.pth
    python scripts/export_inception.py --weights pt_inception-2015-12-05-6726825d.pth --out inception.pt
    hierrel eval ... --backbone torchscript:inception.pt@299

The traced module takes [N, 3, 299, 299] floats in [0, 1] (hierrel resizes its 256²
renders bilinearly, as pytorch-fid does) and returns [N, 2048].
"""

import argparse

import torch
import pytorch_fid.inception as fid_inception


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--weights", required=True, help="pt_inception-2015-12-05-6726825d.pth")
    p.add_argument("--out", required=True)
    a = p.parse_args()
    state = torch.load(a.weights, map_location="cpu")
    # fid_inception_v3() downloads the weights; hand it the local file instead.
    fid_inception.load_state_dict_from_url = lambda *args, **kw: state
    net = fid_inception.InceptionV3([fid_inception.InceptionV3.BLOCK_INDEX_BY_DIM[2048]],
                                    resize_input=True, normalize_input=True, use_fid_inception=True).eval()

    class Pool3(torch.nn.Module):
        def __init__(self, inner):
            super().__init__()
            self.inner = inner

        def forward(self, x):
            return self.inner(x)[0].flatten(1)

    traced = torch.jit.trace(Pool3(net), torch.rand(2, 3, 299, 299))
    traced.save(a.out)
    print(f"export_inception: {a.weights} -> {a.out} (2048-d pool3 features)")


if __name__ == "__main__":
    main()
