"""Reference Python pipeline of hierrel's triplet extraction, for the benchmark.

The same steps as `hierrel_relations::extract`, written the way a Python
researcher would: shapely for rotated-box GIoU, scikit-learn DBSCAN on a
precomputed matrix, scipy.spatial for the weighted Delaunay triangulation (lower
convex hull of the lifted points) and the point-link Delaunay, and the `triangle`
package (Shewchuk's Triangle) for the constrained Delaunay triangulation of C2C.

Usage: python triplets_ref.py SCENES_JSON [--limit N]
Prints one JSON line: rooms, seconds, rooms_per_s, triplets by kind.
"""

import json
import math
import sys
import time

import numpy as np
import shapely
import triangle
from scipy.spatial import ConvexHull, Delaunay, QhullError
from sklearn.cluster import DBSCAN

EPS, MIN_SAMPLES, LAMBDA_GIOU, MAX_ANGLE, MIN_AREA = 1.8, 2, 0.02, 160.0, 1e-6


def corners(o):
    c, s = math.cos(o["yaw"]), math.sin(o["yaw"])
    hx, hz = o["size"][0], o["size"][2]
    ax, az = np.array([c, -s]), np.array([s, c])
    p = np.array([o["position"][0], o["position"][2]])
    return np.array([p + ax * x + az * z for x, z in ((-hx, -hz), (hx, -hz), (hx, hz), (-hx, hz))])


def tri_area(t):
    return 0.5 * abs((t[1][0] - t[0][0]) * (t[2][1] - t[0][1]) - (t[1][1] - t[0][1]) * (t[2][0] - t[0][0]))


def max_angle(t):
    best = 0.0
    for i in range(3):
        u, v = t[(i + 1) % 3] - t[i], t[(i + 2) % 3] - t[i]
        nu, nv = np.linalg.norm(u), np.linalg.norm(v)
        if nu < 1e-12 or nv < 1e-12:
            return 180.0
        best = max(best, math.degrees(math.acos(max(-1.0, min(1.0, float(u @ v / (nu * nv)))))))
    return best


def giou(a, b):
    inter = a.intersection(b).area
    union = a.area + b.area - inter
    hull = shapely.convex_hull(shapely.union(a, b)).area
    if hull <= 0 or union <= 0:
        return 0.0
    return inter / union - (hull - union) / hull


def wdt(pts, w):
    lifted = np.c_[pts, (pts**2).sum(1) - w]
    try:
        hull = ConvexHull(lifted)
    except QhullError:
        return []
    return [list(s) for s, eq in zip(hull.simplices, hull.equations) if eq[2] < -1e-12]


def point_links(pts, tris):
    used = {i for t in tris for i in t}
    missing = [i for i in range(len(pts)) if i not in used]
    if not missing:
        return tris
    if not tris:
        return Delaunay(pts).simplices.tolist()
    out = []
    inside = {k: [] for k in range(len(tris))}
    for m in missing:
        for k, t in enumerate(tris):
            a, b, c = pts[t]
            d = np.array([np.cross(b - a, pts[m] - a), np.cross(c - b, pts[m] - b), np.cross(a - c, pts[m] - c)])
            if (d >= -1e-12).all() or (d <= 1e-12).all():
                inside[k].append(m)
                break
    for k, t in enumerate(tris):
        if not inside[k]:
            out.append(t)
            continue
        ids = list(t) + inside[k]
        out += [[ids[i] for i in s] for s in Delaunay(pts[ids]).simplices]
    return out


def even_odd(p, poly):
    """Even-odd point in polygon (the inner ring may wind round on itself)."""
    inside = False
    for (ax, ay), (bx, by) in zip(poly, np.roll(poly, 1, axis=0)):
        if (ay > p[1]) != (by > p[1]) and p[0] < ax + (p[1] - ay) * (bx - ax) / (by - ay):
            inside = not inside
    return inside


def c2c(objs, cs, boxes):
    for i, j in ((0, 1), (0, 2), (1, 2)):
        if boxes[objs[i]].intersection(boxes[objs[j]]).area > 1e-9:
            return []
    v = np.concatenate([cs[o] for o in objs])
    hull = ConvexHull(v).vertices
    inner = [i for i in range(12) if i not in set(hull)]
    centre = v.mean(0)
    inner.sort(key=lambda i: math.atan2(v[i][1] - centre[1], v[i][0] - centre[0]))
    segs = [[4 * s + k, 4 * s + (k + 1) % 4] for s in range(3) for k in range(4)]
    segs += [[hull[i], hull[(i + 1) % len(hull)]] for i in range(len(hull))]
    if len(inner) >= 2:
        # Every inner-ring edge, as the paper defines the ring; Triangle splits crossing
        # segments at inserted vertices. Only an edge that runs along a box edge is left
        # out (Triangle loops forever on overlapping collinear segments; the box edge is
        # a segment already).
        ring = [[inner[i], inner[(i + 1) % len(inner)]] for i in range(len(inner) if len(inner) > 2 else 1)]
        for a, b in ring:
            seg = shapely.LineString([v[a], v[b]])
            if not any(seg.overlaps(boxes[o].exterior) for o in objs):
                segs.append([a, b])
    try:
        t = triangle.triangulate({"vertices": v, "segments": np.array(segs)}, "p")
    except Exception:
        return []
    ring = v[inner] if len(inner) >= 3 else None
    pts = t.get("vertices", v)
    out = []
    for tri in t.get("triangles", []):
        # Vertices from 12 on are Triangle's crossing points.
        if len({i // 4 for i in tri if i < 12}) < 2 and all(i < 12 for i in tri):
            continue
        p = pts[tri]
        if tri_area(p) < MIN_AREA:
            continue
        c = p.mean(0)
        if any(boxes[o].contains(shapely.Point(c)) for o in objs) or (ring is not None and even_odd(c, ring)):
            continue
        out.append(tri)
    return out


def extract(room):
    objs = room["objects"]
    n = len(objs)
    counts = {"o2r": 0, "o2o": 0, "c2c": 0}
    if n == 0:
        return counts
    cs = [corners(o) for o in objs]
    boxes = [shapely.Polygon(c) for c in cs]
    cen = np.array([[o["position"][0], o["position"][2]] for o in objs])
    m = np.zeros((n, n))
    for i in range(n):
        for j in range(i + 1, n):
            m[i, j] = m[j, i] = np.linalg.norm(cen[i] - cen[j]) + LAMBDA_GIOU * (1 - giou(boxes[i], boxes[j]))
    labels = DBSCAN(eps=EPS, min_samples=MIN_SAMPLES, metric="precomputed").fit(m).labels_
    vol = np.array([np.prod(o["size"]) for o in objs])
    w = vol  # WDT weight: product of half-extents
    area = np.array([o["size"][0] * o["size"][2] for o in objs])
    for r in sorted(set(labels) - {-1}):
        mem = np.where(labels == r)[0]
        dom = mem[np.argmax(area[mem])]
        lo, hi = cen[mem].min(0), cen[mem].max(0)
        rect = [lo, [hi[0], lo[1]], hi, [lo[0], hi[1]]]
        for k in range(4):
            t = np.array([cen[dom], rect[k], rect[(k + 1) % 4]])
            if tri_area(t) >= MIN_AREA and max_angle(t) <= MAX_ANGLE:
                counts["o2r"] += 1
        # Coincident centroids (a lamp above a table) are triangulated once.
        reps, twins = [], 0
        for i in mem:
            if any(np.linalg.norm(cen[i] - cen[r]) < 2e-3 for r in reps):
                twins += 1
            else:
                reps.append(i)
        reps = np.array(reps)
        pts = cen[reps]
        if len(reps) == 1:
            counts["o2o"] += len(mem) - 1
            continue
        d = pts - pts[0]
        if len(reps) == 2 or np.linalg.matrix_rank(d, tol=1e-6 * np.abs(d).max()) < 2:
            counts["o2o"] += len(reps) - 1 + twins
            continue
        tris = point_links(pts, wdt(pts, w[reps]))
        tris = [t for t in tris if tri_area(pts[t]) >= MIN_AREA]
        counts["o2o"] += len(tris)
        for t in {tuple(sorted(reps[list(t)])) for t in tris}:
            counts["c2c"] += len(c2c(list(t), cs, boxes))
    return counts


def main():
    scenes = json.load(open(sys.argv[1]))["scenes"]
    if "--limit" in sys.argv:
        scenes = scenes[: int(sys.argv[sys.argv.index("--limit") + 1])]
    t = time.perf_counter()
    total = {"o2r": 0, "o2o": 0, "c2c": 0}
    for s in scenes:
        for k, v in extract(s).items():
            total[k] += v
    dt = time.perf_counter() - t
    print(json.dumps({"rooms": len(scenes), "seconds": dt, "rooms_per_s": len(scenes) / dt, **total}))


if __name__ == "__main__":
    main()
