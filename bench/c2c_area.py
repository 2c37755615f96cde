"""C2C area per room, from a data set's scenes.json and a triplets.json written by
`hierrel triplets stats` (docs/triplets.md, issue 17 item 13): the summed area of the
C2C triangles, which is the part of the space between the rings that the C2C loss
sees. Comparing two triplet files of the same scenes shows how much area a change of
the tessellation adds or loses.

Usage: python bench/c2c_area.py SCENES_JSON TRIPLETS_JSON [TRIPLETS_JSON ...]
Prints one line per triplets file: rooms, mean/median C2C area per room (m²),
triangles, crossing vertices used.
"""

import json
import statistics
import sys

import numpy as np


def corners(obj):
    """Footprint corners (x, z), counter-clockwise from local (-x, -z), as hierrel's
    OrientedBox::corners: local x axis (cos, -sin), local z axis (sin, cos)."""
    cx, cz = obj["position"][0], obj["position"][2]
    hx, hz = obj["size"][0], obj["size"][2]
    c, s = np.cos(obj["yaw"]), np.sin(obj["yaw"])
    out = []
    for sx, sz in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
        lx, lz = sx * hx, sz * hz
        out.append((cx + c * lx + s * lz, cz - s * lx + c * lz))
    return np.array(out)


def crossing(a, b, c, d):
    r, s = b - a, d - c
    den = r[0] * s[1] - r[1] * s[0]
    den = max(den, 1e-9) if den >= 0 else min(den, -1e-9)
    t = ((c - a)[0] * s[1] - (c - a)[1] * s[0]) / den
    return a + r * min(max(t, 0.0), 1.0)


def resolve(v, cs):
    if "Corner" in v:
        o, k = v["Corner"]
        return cs[o][k % 4]
    p = v["Crossing"]
    pt = [cs[o][k % 4] for o, k in p["a"] + p["b"]]
    return crossing(*pt)


def main():
    scenes = json.load(open(sys.argv[1]))["scenes"]
    for path in sys.argv[2:]:
        rooms = json.load(open(path))["rooms"]
        assert len(rooms) == len(scenes), f"{path}: {len(rooms)} rooms, the scenes {len(scenes)}"
        areas, tris, crossings = [], 0, 0
        for scene, room in zip(scenes, rooms):
            cs = [corners(o) for o in scene["objects"]]
            total = 0.0
            for t in room["triplets"]:
                if t["kind"] != "c2c":
                    continue
                p = [resolve(v, cs) for v in t["v"]]
                total += 0.5 * abs((p[1][0] - p[0][0]) * (p[2][1] - p[0][1]) - (p[1][1] - p[0][1]) * (p[2][0] - p[0][0]))
                tris += 1
                crossings += sum("Crossing" in v for v in t["v"])
            areas.append(total)
        print(json.dumps({
            "triplets": path, "rooms": len(rooms), "mean_area_m2": round(statistics.mean(areas), 4),
            "median_area_m2": round(statistics.median(areas), 4), "triangles": tris,
            "triangle_vertices_on_crossings": crossings,
        }))


if __name__ == "__main__":
    main()
