"""Collects `metrics.json` files (from `hierrel eval`) into one markdown table.

    .venv/bin/python examples/results_table.py out/paper/uncond/*/metrics.json
    .venv/bin/python examples/results_table.py --seeds out/ship/*-none-s[123]/metrics.json

With `--seeds` the folders that differ only in a trailing `-s<seed>` are one row: the
mean over the seeds ± the spread (max − min), as docs/results.md reports them, with
the wall adherence (mean over the wall classes of the share of instances with their
back within 10 cm of a wall; data 1.0) and the chairs facing a table.

    .venv/bin/python examples/results_table.py --pairs out/ship/M-none-s[123]/metrics.json out/ship/M-baseline-none-s[123]/metrics.json

With `--pairs` the seed groups, in the order they first appear, are taken two by two
(triplet model, then its baseline): one row per pair with the relative change of each
metric, triplet against baseline, marked * where the difference of the means is beyond
twice the larger of the two seed spreads (the test docs/results.md applies).

    .venv/bin/python examples/results_table.py --against none out/paper/losses/B/*-s[123]/metrics.json

With `--against NAME` every other seed group is compared with the control group NAME
in the same way (the ablation tables: each variant against "none" or "all").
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


def seed_groups(paths):
    """metrics.json paths → {folder name without its -s<seed>: [metrics, ...]}, in the
    order the names first appear."""
    groups = {}
    for p in paths:
        name = re.sub(r"-s\d+$", "", Path(p).parent.name)
        groups.setdefault(name, []).append(json.loads(Path(p).read_text()))
    return groups


PAIR_COLUMNS = [("FID", "fid"), ("SCA", "sca"), ("Col_obj", "col_obj"), ("Col_scene", "col_scene"),
                ("R_out", "r_out"), ("D_obj", "d_obj")]


def pair_change(a, b):
    """Relative change of the mean of seeds `a` against that of `b` (floats, Nones
    dropped) as '+x %', with ' *' when |mean a − mean b| > 2 × the larger seed spread;
    '–' where either side has no value or b's mean is 0."""
    a = [x for x in a if x is not None]
    b = [x for x in b if x is not None]
    if not a or not b:
        return "–"
    ma, mb = sum(a) / len(a), sum(b) / len(b)
    if mb == 0:
        return "–"
    spread = max(max(a) - min(a), max(b) - min(b))
    beyond = len(a) > 1 and len(b) > 1 and abs(ma - mb) > 2 * spread
    return f"{100 * (ma - mb) / mb:+.0f} %" + (" *" if beyond else "")


def change_rows(pairs_of_groups, head):
    print(f"| {head} | seeds | " + " | ".join(c[0] for c in PAIR_COLUMNS) + " |")
    print("|---|---:|" + "---:|" * len(PAIR_COLUMNS))
    for (na, ma), (nb, mb) in pairs_of_groups:
        cells = [pair_change([m.get(k) for m in ma], [m.get(k) for m in mb]) for _, k in PAIR_COLUMNS]
        print(f"| {na} vs {nb} | {len(ma)} / {len(mb)} | " + " | ".join(cells) + " |")


def pairs(paths):
    groups = list(seed_groups(paths).items())
    if len(groups) % 2:
        sys.exit(f"--pairs: {len(groups)} seed groups ({', '.join(n for n, _ in groups)}): expected an even number "
                 "(each triplet model followed by its baseline)")
    change_rows(zip(groups[::2], groups[1::2]), "model vs baseline")


def against(control, paths):
    groups = seed_groups(paths)
    if control not in groups:
        sys.exit(f"--against {control}: no seed group named '{control}' among {', '.join(groups) or 'no paths'}")
    change_rows([((n, ms), (control, groups[control])) for n, ms in groups.items() if n != control],
                f"variant vs {control}")


def over_seeds(paths):
    groups = seed_groups(paths)
    cols = COLUMNS + [("wall", wall_mean, 3), ("facing", "facing_generated", 3), ("doors blocked", "doors_blocked", 3)]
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
    if not args or "-h" in args or "--help" in args:
        print(__doc__)
        sys.exit(0 if args else 2)
    if "--against" in args:
        i = args.index("--against")
        if i + 1 >= len(args):
            sys.exit("--against: expected the name of the control group (a folder name without its -s<seed>)")
        control, args = args[i + 1], args[:i] + args[i + 2:]
        modes = {"--against": lambda paths: against(control, paths)}
        args = ["--against"] + args
    else:
        modes = {"--seeds": over_seeds, "--pairs": pairs}
    chosen = [modes[a] for a in args if a in modes]
    paths = [a for a in args if a not in modes]
    unknown = [a for a in paths if a.startswith("-")]
    if unknown:
        sys.exit(f"unknown option {unknown[0]}: expected --seeds, --pairs, --against NAME or metrics.json paths")
    missing = [p for p in paths if not Path(p).is_file()]
    if missing:
        sys.exit(f"{missing[0]}: no such metrics file (expected the metrics.json of a `hierrel eval` run)")
    (chosen[-1] if chosen else per_seed)(paths)
    backbones = {json.loads(Path(p).read_text())["backbone"] for p in paths}
    print(f"\nBackbone: {', '.join(sorted(b or 'none' for b in backbones))}.")


if __name__ == "__main__":
    main(sys.argv[1:])
