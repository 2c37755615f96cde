"""How far the wall pieces of generated rooms stand from their wall, beside the data.

    .venv/bin/python examples/wall_gaps.py out/paper/data/livingroom/scenes.json GEN_DIR [GEN_DIR...]

`hierrel eval --floor-conditioned` reports the wall adherence as a share (an instance's
back edge within 10 cm of the floor outline); this prints the distribution behind it:
for the wall classes (those whose reference instances stand against a wall in at least
80 % of the cases, as the eval picks them), the distance in metres from the midpoint of
each instance's back edge (local −z) to the nearest edge of its room's floor outline,
signed: positive on the floor, negative behind the wall (the back through it) — median,
quartiles, the share behind the wall (more than 1 cm, the eval's tolerance), the share
against it (on the floor within 10 cm, or at most 1 cm behind: the eval's wall
adherence) and the share 10–40 cm in front of it. The reference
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


def point_in_polygon(p, poly):
    """Even-odd ray casting along +x."""
    x, z = p
    inside = False
    for i in range(len(poly)):
        (x1, z1), (x2, z2) = poly[i], poly[(i + 1) % len(poly)]
        if (z1 > z) != (z2 > z) and x < x1 + (z - z1) * (x2 - x1) / (z2 - z1):
            inside = not inside
    return inside


def back_gap(room, obj):
    """Signed distance (m) from the midpoint of the object's back edge to the floor
    outline: positive on the floor, negative behind the wall."""
    x, _, z = obj["position"]
    depth, yaw = obj["size"][2], obj["yaw"]  # half extents; yaw about +y, front is local +z
    bx, bz = x - depth * math.sin(yaw), z - depth * math.cos(yaw)
    polys = room["floor"]["polygons"]
    d = min(segment_distance((bx, bz), poly[i], poly[(i + 1) % len(poly)]) for poly in polys for i in range(len(poly)))
    return d if any(point_in_polygon((bx, bz), poly) for poly in polys) else -d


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


BEHIND_TOL = 0.01  # the eval's WALL_BEHIND_TOL_M
AGAINST = 0.1  # the eval's WALL_DISTANCE_M


def against(g):
    return (g >= -BEHIND_TOL) & (g <= AGAINST)


def summary(g):
    g = np.asarray(g)
    return (
        f"{len(g)} | {np.median(g):+.3f} | {np.percentile(g, 25):+.3f} to {np.percentile(g, 75):+.3f} | "
        f"{(g < -BEHIND_TOL).mean():.3f} | {against(g).mean():.3f} | {((g > AGAINST) & (g <= 0.4)).mean():.3f}"
    )


def main(argv):
    if len(argv) < 3:
        sys.exit(__doc__)
    ref = gaps_by_class(load_rooms(argv[1]))
    wall = sorted(c for c, g in ref.items() if np.mean(against(np.asarray(g))) >= 0.8)
    print("| rooms | wall pieces | median gap (m) | quartiles (m) | behind the wall | against it | 10–40 cm |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for path in argv[1:]:
        by = gaps_by_class(load_rooms(path))
        g = [d for c in wall for d in by.get(c, [])]
        print(f"| {path} | " + (summary(g) if g else "0 | – | – | – | – | –") + " |")
    print(f"\nwall classes: {', '.join(wall)}")


if __name__ == "__main__":
    main(sys.argv)
