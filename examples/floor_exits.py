"""What the objects that leave their floor are, per folder of generated floor rooms.

    .venv/bin/python examples/floor_exits.py GEN_DIR [GEN_DIR...]

For each GEN_DIR (room files of `hierrel generate --floor ... --out GEN_DIR`) prints the
share of objects with more than 1 % of their footprint off the floor (R_out's rule; the
footprint sampled on a 24 x 24 grid, so a few points from the eval's exact clipping),
split into those that cross the floor's bounding box (through a straight outer wall; in a
rectangular room every one) and those within 5 mm of the box in a room with a notch (in
the notch); the median and quartiles of how far the first ones
reach beyond the box (metres); and the classes most often off the floor. docs/results.md,
"The floor-support clamp", was measured with it (`--floor-clamp false` rooms).
"""

import glob
import json
import math
import sys
from collections import Counter

import numpy as np

GRID = np.linspace(-1.0, 1.0, 24)


def inside(px, pz, poly):
    """Even-odd test of the points (px, pz) against one polygon."""
    hit = np.zeros(px.shape, bool)
    for i in range(len(poly)):
        (x1, z1), (x2, z2) = poly[i], poly[(i + 1) % len(poly)]
        dz = (z2 - z1) if z2 != z1 else 1e-12
        hit ^= ((z1 > pz) != (z2 > pz)) & (px < x1 + (pz - z1) * (x2 - x1) / dz)
    return hit


def report(folder):
    files = sorted(p for p in glob.glob(folder + "/*.json") if not p.endswith("settle.json"))
    if not files:
        sys.exit(f"{folder}: no room files (expected the *.json rooms of `hierrel generate --out`)")
    total, off, through, notch, depth, by_class, all_class = 0, 0, 0, 0, [], Counter(), Counter()
    for f in files:
        room = json.load(open(f))
        polys = room["floor"]["polygons"]
        pts = np.array([p for poly in polys for p in poly])
        (xmin, zmin), (xmax, zmax) = pts.min(0), pts.max(0)
        has_notch = sum(len(poly) for poly in polys) > 4
        for o in room["objects"]:
            (hx, _, hz), (x, _, z), yaw = o["size"], o["position"], o["yaw"]
            c, s = math.cos(yaw), math.sin(yaw)
            lx, lz = GRID[:, None] * hx, GRID[None, :] * hz
            px, pz = x + lx * c + lz * s, z - lx * s + lz * c
            on = np.zeros(px.shape, bool)
            for poly in polys:
                on |= inside(px, pz, poly)
            total += 1
            all_class[o["class"]] += 1
            if 1.0 - on.mean() <= 0.01:
                continue
            off += 1
            by_class[o["class"]] += 1
            beyond = max(xmin - px.min(), px.max() - xmax, zmin - pz.min(), pz.max() - zmax)
            if beyond > 0.005 or not has_notch:
                through += 1
                depth.append(max(beyond, 0.0))
            else:
                notch += 1
    n = max(total, 1)
    print(f"{folder}: {len(files)} rooms, {total} objects; off the floor {off / n:.3f}: "
          f"through a straight wall {through / n:.3f}, in a notch only {notch / n:.3f}")
    if depth:
        q = np.percentile(depth, [50, 25, 75])
        print(f"  beyond the wall (m): median {q[0]:.3f}, quartiles {q[1]:.3f} to {q[2]:.3f}")
    print("  most often: " + ", ".join(f"{k} {v} of {all_class[k]}" for k, v in by_class.most_common(6)))


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    for d in sys.argv[1:]:
        report(d)
