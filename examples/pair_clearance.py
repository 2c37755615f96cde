"""How precisely a model places one class beside another: the clearance between the
footprints of an anchor (default double_bed) and each neighbour (default nightstand)
standing beside it, measured along the anchor's width in the anchor's own frame
(negative: the neighbour is inside the anchor). The data puts nightstands 2-8 cm from
the bed; a model that has learnt the relation only roughly shows a wide spread.
docs/results.md ("What the collisions are") reports it.

    .venv/bin/python examples/pair_clearance.py DATA_OR_ROOMS [MORE...] [--anchor C] [--neighbour C]
"""

import argparse
import math

import numpy as np

import hierrel


def clearances(scenes, anchor, neighbour):
    out = []
    for s in scenes:
        cls, pos, size, yaw = s.classes, s.positions, s.sizes, s.yaws
        for a in (i for i, c in enumerate(cls) if c == anchor):
            ca, sa = math.cos(yaw[a]), math.sin(yaw[a])
            for b in (i for i, c in enumerate(cls) if c == neighbour):
                dx, dz = pos[b, 0] - pos[a, 0], pos[b, 2] - pos[a, 2]
                # The neighbour's offset in the anchor's frame (the scenes' yaw convention).
                lx, lz = ca * dx - sa * dz, sa * dx + ca * dz
                if abs(lz) > size[a, 2] + 0.3 or abs(lx) > size[a, 0] + 1.0:
                    continue  # not beside the anchor
                rel = yaw[b] - yaw[a]
                half = abs(math.cos(rel)) * size[b, 0] + abs(math.sin(rel)) * size[b, 2]
                out.append(abs(lx) - size[a, 0] - half)
    return np.array(out)


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("sets", nargs="+", help="data-set folders, scene files or folders of generated rooms")
    p.add_argument("--anchor", default="double_bed")
    p.add_argument("--neighbour", default="nightstand")
    a = p.parse_args()
    print(f"clearance {a.neighbour} beside {a.anchor}, metres: pairs, 5/25/50/75/95th percentiles, IQR")
    for path in a.sets:
        c = clearances(hierrel.load_scenes(path), a.anchor, a.neighbour)
        if c.size == 0:
            print(f"{path}: no {a.neighbour} beside a {a.anchor}")
            continue
        q = np.percentile(c, [5, 25, 50, 75, 95])
        print(f"{path}: {c.size} pairs, " + " ".join(f"{v:+.3f}" for v in q) + f", IQR {q[3] - q[1]:.3f}")


if __name__ == "__main__":
    main()
