"""The guidance ablation table (docs/results.md) from examples/paper_guidance.sh's output:
one markdown row per model and row name, FID/KID/SCA where the row was scored with the
image metrics, the designer metrics, and the settle step's displacement.

    .venv/bin/python examples/guidance_table.py [out/paper/guidance]
"""

import json
import sys
from pathlib import Path

from results_table import fmt, wall_mean

ORDER = ["raw", "collision", "floor", "all", "settle-only", "settle-square", "all-settle", "all-settle-square"]


def main(root):
    print("| model | seed | row | FID ↓ | KID×1000 ↓ | SCA (0.5) | CKL×100 ↓ | Col_obj ↓ | Col_scene ↓ | R_out ↓ | "
          "D_obj ↓ | facing | wall | settle mean / max m | unresolved |")
    print("|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for model_dir in sorted(Path(root).iterdir()):
        for seed_dir in sorted(model_dir.iterdir()):
            rows = {p.parent.name: p for p in seed_dir.glob("*/metrics.json")}
            for name in sorted(rows, key=lambda n: ORDER.index(n) if n in ORDER else len(ORDER)):
                m = json.loads(rows[name].read_text())
                st = m.get("settle") or {}
                settle = f"{st['mean_moved_m']:.3f} / {st['max_moved_m']:.2f}" if st else "–"
                print(f"| {model_dir.name} | {seed_dir.name} | {name} | {fmt(m['fid'], 2)} | {fmt(m['kid_x1000'], 2)} | "
                      f"{fmt(m['sca'])} | {fmt(m['ckl_x100'], 2)} | {fmt(m['col_obj'])} | {fmt(m['col_scene'])} | "
                      f"{fmt(m['r_out'])} | {fmt(m['d_obj'])} | {fmt(m.get('facing_generated'))} | {fmt(wall_mean(m))} | "
                      f"{settle} | {st.get('unresolved_rooms', '–')} |")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "out/paper/guidance")
