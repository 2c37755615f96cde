"""How far the wall pieces of generated rooms stand from their wall, beside the data.

    .venv/bin/python examples/wall_gaps.py out/paper/data/livingroom/scenes.json GEN_DIR [GEN_DIR...]

`hierrel eval --floor-conditioned` reports the wall adherence as a share (an instance's
back edge within 10 cm of the floor outline); this prints the distribution behind it:
for the wall classes (those whose reference instances stand against a wall in at least
80 % of the cases, as the eval picks them), the distance in metres from the midpoint of
each instance's back edge (local −z) to the nearest edge of its room's floor outline —
median, quartiles, and the shares within 10 cm and between 10 and 40 cm. The reference
is a scene set (`scenes.json`, its training split); each GEN_DIR is a folder of
generated room files (`hierrel generate --out GEN_DIR`).
"""

import json
import math
import sys
from pathlib import Path

import numpy as np


def segment_distance(p, a, b):
    a, b, p = np.asarray(a), np.asarray(b), np.asarray(p)
    d = b - a
    t = np.clip(np.dot(p - a, d) / max(float(np.dot(d, d)), 1e-12), 0.0, 1.0)
    return float(np.linalg.norm(p - (a + t * d)))


def back_gap(room, obj):
    """Distance (m) from the midpoint of the object's back edge to the floor outline."""
    x, _, z = obj["position"]
    depth, yaw = obj["size"][2], obj["yaw"]  # half extents; yaw about +y, front is local +z
    bx, bz = x - depth * math.sin(yaw), z - depth * math.cos(yaw)
    return min(
        segment_distance((bx, bz), poly[i], poly[(i + 1) % len(poly)])
        for poly in room["floor"]["polygons"]
        for i in range(len(poly))
    )


def gaps_by_class(rooms):
    out = {}
    for room in rooms:
        for obj in room["objects"]:
            out.setdefault(obj["class"], []).append(back_gap(room, obj))
    return out


def load_rooms(path):
    p = Path(path)
    if p.is_file():
        scenes = json.loads(p.read_text())["scenes"]
        return [r for r in scenes if r.get("split") != "test"]
    files = sorted(f for f in p.glob("*.json") if f.name != "settle.json")
    if not files:
        sys.exit(f"{path}: no room files (*.json) in this folder")
    return [json.loads(f.read_text()) for f in files]


def summary(g):
    g = np.asarray(g)
    return (
        f"{len(g)} | {np.median(g):.3f} | {np.percentile(g, 25):.3f}–{np.percentile(g, 75):.3f} | "
        f"{(g < 0.1).mean():.3f} | {((g >= 0.1) & (g < 0.4)).mean():.3f}"
    )


def main(argv):
    if len(argv) < 3:
        sys.exit(__doc__)
    ref = gaps_by_class(load_rooms(argv[1]))
    wall = sorted(c for c, g in ref.items() if np.mean(np.asarray(g) < 0.1) >= 0.8)
    print("| rooms | wall pieces | median gap (m) | quartiles (m) | < 10 cm | 10–40 cm |")
    print("|---|---:|---:|---:|---:|---:|")
    for path in argv[1:]:
        by = gaps_by_class(load_rooms(path))
        g = [d for c in wall for d in by.get(c, [])]
        print(f"| {path} | " + (summary(g) if g else "0 | – | – | – | –") + " |")
    print(f"\nwall classes: {', '.join(wall)}")


if __name__ == "__main__":
    main(sys.argv)
