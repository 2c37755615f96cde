"""Collects `metrics.json` files (from `hierrel eval`) into one markdown table.

    .venv/bin/python examples/results_table.py out/paper/uncond/*/metrics.json
    .venv/bin/python examples/results_table.py --seeds out/ship/*-none-s[123]/metrics.json

With `--seeds` the folders that differ only in a trailing `-s<seed>` are one row: the
mean over the seeds ± the spread (max − min), as docs/results.md reports them, with
the wall adherence (mean over the wall classes of the share of instances with their
back within 10 cm of a wall; data 1.0) and the chairs facing a table.
"""

import json
import re
import sys
from pathlib import Path

COLUMNS = [("FID ↓", "fid", 2), ("KID×1000 ↓", "kid_x1000", 2), ("SCA (0.5)", "sca", 3), ("CKL×100 ↓", "ckl_x100", 2),
           ("Col_obj ↓", "col_obj", 3), ("Col_scene ↓", "col_scene", 3), ("R_out ↓", "r_out", 3),
           ("D_obj ↓", "d_obj", 3)]


def fmt(v, d=3):
    return "–" if v is None else f"{v:.{d}f}"


def wall_mean(m):
    """Mean over the wall classes of a metrics.json of the share of instances against a
    wall; classes the model never generated have no share and do not count."""
    v = [c["generated"] for c in m.get("wall") or [] if c.get("generated") is not None]
    return sum(v) / len(v) if v else None


def per_seed(paths):
    print("| model | rooms | " + " | ".join(c[0] for c in COLUMNS) + " |")
    print("|---|---:|" + "---:|" * len(COLUMNS))
    for p in paths:
        m = json.loads(Path(p).read_text())
        cells = " | ".join(fmt(m[k], d) for _, k, d in COLUMNS)
        print(f"| {Path(p).parent.name} | {m['n_generated']} | {cells} |")


def over_seeds(paths):
    groups = {}
    for p in paths:
        name = re.sub(r"-s\d+$", "", Path(p).parent.name)
        groups.setdefault(name, []).append(json.loads(Path(p).read_text()))
    cols = COLUMNS + [("wall", wall_mean, 3), ("facing", "facing_generated", 3)]
    print("| model | seeds | " + " | ".join(c[0] for c in cols) + " |")
    print("|---|---:|" + "---:|" * len(cols))
    for name, ms in groups.items():
        cells = []
        for _, k, d in cols:
            v = [k(m) if callable(k) else m.get(k) for m in ms]
            v = [x for x in v if x is not None]
            cells.append("–" if not v else f"{sum(v) / len(v):.{d}f}" + (f" ± {max(v) - min(v):.{d}f}" if len(v) > 1 else ""))
        print(f"| {name} | {len(ms)} | " + " | ".join(cells) + " |")


def main(args):
    seeds = "--seeds" in args
    paths = [a for a in args if a != "--seeds"]
    (over_seeds if seeds else per_seed)(paths)
    backbones = {json.loads(Path(p).read_text())["backbone"] for p in paths}
    print(f"\nBackbone: {', '.join(sorted(b or 'none' for b in backbones))}.")


if __name__ == "__main__":
    main(sys.argv[1:])
