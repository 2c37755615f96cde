"""Collects `metrics.json` files (from `hierrel eval`) into one markdown table.

    .venv/bin/python examples/results_table.py out/paper/uncond/*/metrics.json
"""

import json
import sys
from pathlib import Path


def fmt(v, d):
    return "–" if v is None else f"{v:.{d}f}"


def main(paths):
    print("| model | rooms | FID ↓ | KID×1000 ↓ | SCA (0.5) | CKL×100 ↓ | Col_obj ↓ | Col_scene ↓ | R_out ↓ | D_obj ↓ |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for p in paths:
        m = json.loads(Path(p).read_text())
        name = Path(p).parent.name
        print(f"| {name} | {m['n_generated']} | {fmt(m['fid'], 2)} | {fmt(m['kid_x1000'], 2)} | {fmt(m['sca'], 3)} | "
              f"{fmt(m['ckl_x100'], 2)} | {fmt(m['col_obj'], 3)} | {fmt(m['col_scene'], 3)} | {fmt(m['r_out'], 3)} | "
              f"{fmt(m['d_obj'], 3)} |")
    backbones = {json.loads(Path(p).read_text())["backbone"] for p in paths}
    print(f"\nBackbone: {', '.join(sorted(b or 'none' for b in backbones))}.")


if __name__ == "__main__":
    main(sys.argv[1:])
