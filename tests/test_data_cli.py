"""End-to-end tests of the data commands against numpy, the reference reader and
writer of the ATISS/DiffuScene files."""

import csv
import json
import os
import urllib.parse
from collections import Counter
from pathlib import Path

import numpy as np
from PIL import Image

from conftest import load_set

BEDROOM_CLASSES = [
    "armchair", "bookshelf", "cabinet", "ceiling_lamp", "chair", "children_cabinet", "coffee_table", "desk",
    "double_bed", "dressing_chair", "dressing_table", "kids_bed", "nightstand", "pendant_lamp", "shelf",
    "single_bed", "sofa", "stool", "table", "tv_stand", "wardrobe",
]


def test_synth_is_deterministic_and_split(hierrel, bedrooms, tmp_path):
    hierrel("data", "synth", "--room", "bedroom", "--count", "40", "--seed", "11", "--out", tmp_path / "a")
    hierrel("data", "synth", "--room", "bedroom", "--count", "40", "--seed", "12", "--out", tmp_path / "b")
    same = (Path(bedrooms) / "scenes.json").read_bytes()
    assert (tmp_path / "a" / "scenes.json").read_bytes() == same
    assert (tmp_path / "b" / "scenes.json").read_bytes() != same
    s = load_set(bedrooms)
    assert s["format"] == "hierrel.scene_set" and s["version"] == 1
    splits = [r["split"] for r in s["scenes"]]
    assert splits.count("test") == 8 and splits.count("train") == 32
    for r in s["scenes"]:
        assert 3 <= len(r["objects"]) <= 12
        assert any(o["class"] in ("double_bed", "single_bed", "kids_bed") for o in r["objects"])


def test_numpy_reads_our_boxes_npz(hierrel, bedrooms, tmp_path):
    out = tmp_path / "atiss"
    hierrel("data", "export-atiss", bedrooms, "--out", out)
    stats = json.loads((out / "dataset_stats.txt").read_text())
    assert stats["object_types"] == BEDROOM_CLASSES
    assert stats["class_labels"][-2:] == ["start", "end"]
    s = load_set(bedrooms)
    room = s["scenes"][3]
    z = np.load(out / f"hierrel_{room['id']}" / "boxes.npz")  # synthetic ids: <json_path>_<scene_id>
    n = len(room["objects"])
    assert z["class_labels"].shape == (n, 23)
    assert z["translations"].shape == (n, 3) and z["translations"].dtype == np.float32
    assert z["angles"].shape == (n, 1)
    assert z["room_layout"].shape == (256, 256, 1)
    assert str(z["scene_type"]) == "bedroom"
    assert str(z["scene_id"]) == room["id"]
    assert z["uids"].dtype.kind == "U"
    np.testing.assert_allclose(z["translations"], [o["position"] for o in room["objects"]], rtol=0, atol=1e-6)
    np.testing.assert_allclose(z["sizes"], [o["size"] for o in room["objects"]], rtol=0, atol=1e-6)
    labels = [stats["class_labels"][i] for i in z["class_labels"].argmax(1)]
    assert labels == [o["class"] for o in room["objects"]]
    # Bounds are the train rooms' min/max.
    train = [o for r in s["scenes"] if r["split"] == "train" for o in r["objects"]]
    t = np.array([o["position"] for o in train], dtype=np.float32)
    np.testing.assert_allclose(stats["bounds_translations"], np.concatenate([t.min(0), t.max(0)]), atol=1e-6)
    # The floor triangles cover the floor polygon's area.
    v, f = z["floor_plan_vertices"], z["floor_plan_faces"]
    a = v[f[:, 1]] - v[f[:, 0]]
    b = v[f[:, 2]] - v[f[:, 0]]
    tri_area = 0.5 * np.abs(a[:, 0] * b[:, 2] - a[:, 2] * b[:, 0]).sum()
    poly = np.array(room["floor"]["polygons"][0])
    shoelace = 0.5 * abs(np.dot(poly[:, 0], np.roll(poly[:, 1], -1)) - np.dot(poly[:, 1], np.roll(poly[:, 0], -1)))
    assert abs(tri_area - shoelace) < 1e-3


def test_we_read_numpy_written_npz(hierrel, tmp_path):
    d = tmp_path / "atiss" / "scene0_Bedroom-1"
    d.mkdir(parents=True)
    labels = BEDROOM_CLASSES + ["start", "end"]
    cl = np.zeros((3, 23), dtype=np.float64)
    for i, c in enumerate(["double_bed", "nightstand", "wardrobe"]):
        cl[i, labels.index(c)] = 1.0
    np.savez_compressed(
        d / "boxes.npz",
        uids=np.array(["u0", "u1", "u2"]), jids=np.array(["j-bed", "j-ns", ""]),
        scene_id="scene0_Bedroom-1", scene_uid="scene0", scene_type="bedroom", json_path="scene0",
        room_layout=np.zeros((256, 256, 1), dtype=np.uint8),
        floor_plan_vertices=np.array([[-2, 0, -2], [2, 0, -2], [2, 0, 2], [-2, 0, 2]], dtype=np.float32),
        floor_plan_faces=np.array([[0, 2, 1], [0, 3, 2]], dtype=np.int64),
        floor_plan_centroid=np.zeros(3, dtype=np.float32),
        class_labels=cl,
        translations=np.array([[0, 0.5, -0.9], [-1.3, 0.25, -1.7], [1.0, 1.1, 1.6]], dtype=np.float64),
        sizes=np.array([[1, 0.5, 1.05], [0.25, 0.25, 0.2], [0.9, 1.1, 0.3]], dtype=np.float32),
        angles=np.array([[0.0], [0.0], [np.pi]], dtype=np.float32),
        objfeats_32=np.full((3, 32), 0.125, dtype=np.float32),
    )
    json.dump({"class_labels": labels, "object_types": BEDROOM_CLASSES}, open(tmp_path / "atiss" / "dataset_stats.txt", "w"))
    bad = tmp_path / "atiss" / "broken_room"
    bad.mkdir()
    (bad / "boxes.npz").write_bytes(b"PK\x03\x04 truncated")
    p = hierrel("data", "import-atiss", tmp_path / "atiss", "--room", "bedroom", "--out", tmp_path / "imp")
    assert "1 rooms kept, 1 skipped" in p.stdout
    assert "broken_room" in p.stderr and "boxes.npz" in p.stderr
    s = load_set(tmp_path / "imp")
    r = s["scenes"][0]
    assert [o["class"] for o in r["objects"]] == ["double_bed", "nightstand", "wardrobe"]
    assert r["objects"][0]["model_id"] == "j-bed" and "model_id" not in r["objects"][2]
    assert r["objects"][2]["position"] == [1.0, 1.1, 1.6]
    assert r["objects"][1]["feature"][0] == 0.125
    assert s["feature_source"] == {"kind": "external"}


def test_renders_show_class_colours_where_the_boxes_are(hierrel, bedrooms, tmp_path):
    s = load_set(bedrooms)
    room = s["scenes"][0]
    one = tmp_path / "room.json"
    one.write_text(json.dumps({"format": "hierrel.scene", "version": 1, **room}))
    hierrel("render", "topdown", one, "--out", tmp_path / "fid.png")
    img = np.asarray(Image.open(tmp_path / "fid.png").convert("RGB"))
    assert img.shape == (256, 256, 3)
    # Each floor object's centre pixel (if not under a higher object) is not white.
    scale = 256 / 6.2
    bed = next(o for o in room["objects"] if o["class"].endswith("bed"))
    x = int((bed["position"][0] + 3.1) * scale)
    y = int((bed["position"][2] + 3.1) * scale)
    assert tuple(img[y, x]) != (255, 255, 255)
    # Corners of the image are outside any bedroom: white background, no floor.
    assert tuple(img[0, 0]) == (255, 255, 255) and tuple(img[255, 255]) == (255, 255, 255)
    hierrel("render", "topdown", bedrooms, "--style", "view", "--limit", "3", "--out", tmp_path / "views")
    assert len(list((tmp_path / "views").glob("*.png"))) == 3


def test_stats_stand_beside_the_paper(hierrel, bedrooms):
    p = hierrel("data", "stats", bedrooms)
    assert "| double_bed - nightstand |" in p.stdout and "0.571" in p.stdout
    assert "## Class frequencies" in p.stdout


def test_bad_input_is_a_clear_error(hierrel, bedrooms, tmp_path):
    text = (Path(bedrooms) / "scenes.json").read_text()
    (tmp_path / "trunc").mkdir()
    (tmp_path / "trunc" / "scenes.json").write_text(text[: len(text) // 2])
    p = hierrel("data", "stats", tmp_path / "trunc", check=False)
    assert p.returncode == 1 and "scenes.json" in p.stderr and "not valid JSON" in p.stderr
    s = json.loads(text)
    s["scenes"][2]["objects"][1]["class"] = "spaceship"
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / "scenes.json").write_text(json.dumps(s))
    p = hierrel("render", "topdown", tmp_path / "bad", "--out", tmp_path / "x", check=False)
    assert p.returncode == 1
    assert "objects[1].class" in p.stderr and "spaceship" in p.stderr and s["scenes"][2]["id"] in p.stderr
    p = hierrel("data", "synth", "--room", "kitchen", "--out", tmp_path / "k", check=False)
    assert p.returncode == 2 and "kitchen" in p.stderr
    p = hierrel("data", "import-front", "--scenes", tmp_path, "--future", tmp_path / "none", "--room", "bedroom", "--out", tmp_path / "f", check=False)
    assert p.returncode == 1 and "model_info.json" in p.stderr


def _geometry(r, mirrored=False):
    """A room's geometry, mirrored in x = 0 by hand if asked: its objects as a sorted
    list of (class, x, y, z, size, yaw in [0, 2 pi)) and its floor's vertices, sorted."""
    s = -1 if mirrored else 1
    two_pi = round(2 * np.pi, 3)
    objects = sorted(
        (o["class"], round(s * o["position"][0], 4), round(o["position"][1], 4), round(o["position"][2], 4),
         tuple(round(v, 4) for v in o["size"]), round((s * o["yaw"]) % (2 * np.pi), 3) % two_pi)
        for o in r["objects"]
    )
    floor = sorted((round(s * x, 4), round(z, 4)) for ring in r["floor"]["polygons"] for x, z in ring)
    return objects, floor


def test_mirror_writes_the_mirror_images_of_a_split(hierrel, bedrooms, tmp_path):
    rooms = load_set(bedrooms)["scenes"]
    test = [r for r in rooms if r["split"] == "test"]
    hierrel("data", "mirror", bedrooms, "--split", "test", "--out", tmp_path / "m")
    m = load_set(tmp_path / "m")
    assert m["room_type"] == "bedroom" and "mirrored" in m["provenance"]
    assert [r["id"] for r in m["scenes"]] == [r["id"] + "~mirrored" for r in test]
    for a, b in zip(test, m["scenes"]):
        assert b["split"] == "test"
        assert _geometry(b) == _geometry(a, mirrored=True), a["id"]
        assert [d["center"] for d in b["doors"]] == [[-d["center"][0], d["center"][1]] for d in a["doors"]]
    # With the originals: every room, each followed by its mirror image (data.mirrors' set);
    # mirrored twice, a room is itself again.
    hierrel("data", "mirror", bedrooms, "--with-originals", "--out", tmp_path / "w")
    w = load_set(tmp_path / "w")["scenes"]
    assert [r["id"] for r in w[::2]] == [r["id"] for r in rooms] and len(w) == 2 * len(rooms)
    assert all(_geometry(b) == _geometry(a, mirrored=True) for a, b in zip(w[::2], w[1::2]))
    hierrel("data", "mirror", tmp_path / "m", "--out", tmp_path / "mm")
    assert [_geometry(r) for r in load_set(tmp_path / "mm")["scenes"]] == [_geometry(r) for r in test]
    # Errors name the input and what is wrong.
    only_train = [r for r in rooms if r["split"] == "train"]
    (tmp_path / "t").mkdir()
    (tmp_path / "t" / "scenes.json").write_text(json.dumps({**load_set(bedrooms), "scenes": only_train}))
    p = hierrel("data", "mirror", tmp_path / "t", "--split", "test", "--out", tmp_path / "x", check=False)
    assert p.returncode == 1 and str(tmp_path / "t") in p.stderr and "no rooms in split 'test'" in p.stderr
    p = hierrel("data", "mirror", tmp_path / "none", "--out", tmp_path / "x", check=False)
    assert p.returncode == 1 and "none" in p.stderr
    assert not (tmp_path / "x").exists()


def test_venv_has_torch_and_bpy():
    import torch

    assert torch.__version__.startswith("2.13.0")
    import bpy

    assert bpy.app.version[0] == 5


# ---------------------------------------------------------------------------
# The export as ATISS's and DiffuScene's loaders read it. Written from the format
# (CachedThreedFront, _parse_train_stats, CSVSplitsBuilder, the Scale* encodings),
# not from their code: csv rows `scene_id,split`; room folders kept when
# `name.split("_")[1]` is a listed id; bounds as (min, max) arrays and the feature
# bounds as (std, min, max) with [1] the min and [2] the max.

FRONT_ID = "0003d406-5f27-4bbf-94cd-1cff7c310ba1_MasterBedroom-2679"
ODD_IDS = ["bedroom-synth_0_00012", "a_b", "../x", "hierrel_y"]


def featured_set(bedrooms, tmp_path):
    """The bedroom set with seeded 32-d features and ids of every kind."""
    s = load_set(bedrooms)
    rng = np.random.default_rng(5)
    for r in s["scenes"]:
        for o in r["objects"]:
            o["feature"] = [float(np.float32(v)) for v in rng.normal(0.0, 0.7, 32)]
    for r, new in zip(s["scenes"], [FRONT_ID] + ODD_IDS):
        r["id"] = new
    s["feature_source"] = {"kind": "external"}
    for r in s["scenes"]:
        r["feature_source"] = {"kind": "external"}
    d = tmp_path / "set"
    d.mkdir()
    (d / "scenes.json").write_text(json.dumps(s))
    return d, s


def load_splits(path, keep):
    with open(path, newline="") as f:
        data = np.array([row for row in csv.reader(f)])  # a ragged row would fail here
    assert data.ndim == 2 and data.shape[1] == 2
    return [r[0] for r in data if r[1] in keep]


def parse_train_stats(path):
    stats = json.loads(Path(path).read_text())
    t, z, a = stats["bounds_translations"], stats["bounds_sizes"], stats["bounds_angles"]
    f = stats["bounds_objfeats_32"]
    bounds = {
        "translations": (np.array(t[:3]), np.array(t[3:])),
        "sizes": (np.array(z[:3]), np.array(z[3:])),
        "angles": (np.array(a[0]), np.array(a[1])),
        "objfeats_32": (np.array([f[0]]), np.array([f[1]]), np.array([f[2]])),
    }
    for k in ["class_labels", "object_types", "class_frequencies", "class_order", "count_furniture"]:
        assert k in stats, k
    return stats, bounds


def unescape(key):
    """Inverse of the export's key escaping (every byte outside [A-Za-z0-9-] as %XX)."""
    return urllib.parse.unquote(key)


def cached_tags(base, scene_ids):
    return sorted(oi for oi in os.listdir(base) if oi.split("_")[1] in scene_ids)


def scale(x, lo, hi):
    x = np.clip(x.astype(np.float32), lo, hi)
    return 2 * (x - lo) / (hi - lo) - 1


def test_diffuscene_loader_reads_our_export(hierrel, bedrooms, tmp_path):
    d, s = featured_set(bedrooms, tmp_path)
    out = tmp_path / "atiss"
    hierrel("data", "export-atiss", d, "--out", out)
    stats, bounds = parse_train_stats(out / "dataset_stats.txt")
    assert stats["class_labels"] == BEDROOM_CLASSES + ["start", "end"]
    assert stats["object_types"] == BEDROOM_CLASSES
    assert "bounds_objfeats" not in stats  # 32-d features only
    train_rooms = [r for r in s["scenes"] if r["split"] != "test"]
    counts = Counter(o["class"] for r in train_rooms for o in r["objects"])
    cf = stats["count_furniture"]
    assert list(cf.values()) == sorted(cf.values(), reverse=True)
    assert {k: v for k, v in cf.items() if v} == dict(counts)
    assert [stats["class_order"][k] for k in cf] == list(range(len(cf)))
    assert abs(sum(stats["class_frequencies"].values()) - 1) < 1e-9

    # Split membership exactly as CachedThreedFront finds its rooms.
    splits = out / "dataset_splits.csv"
    train_ids = load_splits(splits, ["train", "val"])
    test_ids = load_splits(splits, ["test"])
    train_tags, test_tags = cached_tags(out, train_ids), cached_tags(out, test_ids)
    assert len(train_tags) == len(train_rooms) == 32 and len(test_tags) == 8
    rooms = sorted(p.name for p in out.iterdir() if p.is_dir())
    assert sorted(train_tags + test_tags) == rooms
    assert FRONT_ID in rooms, "a 3D-FRONT id is its own folder, as ATISS names it"

    by_id = {r["id"]: r for r in s["scenes"]}
    feats_train = []
    for tag in train_tags + test_tags:
        z = np.load(out / tag / "boxes.npz")
        for k in ["scene_id", "scene_uid", "scene_type", "json_path"]:
            assert z[k].shape == () and z[k].dtype.kind == "U", k
        assert str(z["scene_uid"]) == tag == f"{z['json_path']}_{z['scene_id']}"
        assert tag.split("_")[1] == str(z["scene_id"])
        assert str(z["scene_type"]) == "bedroom"
        room = next(r for r in s["scenes"] if r["id"] in (tag, unescape(str(z["scene_id"]))))
        n = len(room["objects"])
        assert z["uids"].shape == (n,) and z["uids"].dtype.kind == "U"
        assert z["jids"].shape == (n,) and z["jids"].dtype.kind == "U"
        assert z["room_layout"].shape == (256, 256, 1) and z["room_layout"].dtype == np.uint8
        lay = np.asarray(Image.fromarray(z["room_layout"][:, :, 0]).resize((64, 64), resample=Image.BILINEAR))
        assert lay.astype(np.float32).max() / 255 == 1.0
        v, f, c = z["floor_plan_vertices"], z["floor_plan_faces"], z["floor_plan_centroid"]
        assert v.ndim == 2 and v.shape[1] == 3 and v.dtype == np.float64
        assert f.ndim == 2 and f.shape[1] == 3 and f.dtype == np.int64 and f.max() < len(v)
        assert c.shape == (3,) and c.dtype == np.float64
        cl = z["class_labels"]
        assert cl.shape == (n, 23) and cl.dtype == np.float32
        assert (cl.sum(1) == 1).all() and (cl[:, -2:] == 0).all()
        assert [stats["class_labels"][i] for i in cl.argmax(1)] == [o["class"] for o in room["objects"]]
        # DiffuScene's diffusion encoding drops "start" and keeps "end".
        assert np.concatenate([cl[:, :-2], cl[:, -1:]], axis=-1).shape == (n, 22)
        for k, w in [("translations", 3), ("sizes", 3), ("angles", 1), ("objfeats_32", 32)]:
            assert z[k].shape == (n, w) and z[k].dtype == np.float32, k
        np.testing.assert_array_equal(z["objfeats_32"], np.array([o["feature"] for o in room["objects"]], np.float32))
        if tag in train_tags:
            for k in ["translations", "sizes"]:
                lo, hi = bounds[k]
                assert (z[k] >= lo - 1e-6).all() and (z[k] <= hi + 1e-6).all(), k
                assert np.isfinite(scale(z[k], lo, hi)).all()
            lo, hi = bounds["angles"]
            assert (z["angles"] >= lo - 1e-6).all() and (z["angles"] <= hi + 1e-6).all()
            feats_train.append(z["objfeats_32"])
    # The feature bounds: [0] std, [1] min, [2] max of the train + val features.
    ft = np.concatenate(feats_train)
    std, lo, hi = (b.item() for b in bounds["objfeats_32"])
    assert abs(std - ft.flatten().std()) < 1e-5
    assert abs(lo - ft.min()) < 1e-6 and abs(hi - ft.max()) < 1e-6
    x = scale(ft, bounds["objfeats_32"][1], bounds["objfeats_32"][2])
    assert x.min() == -1 and x.max() == 1
    assert len(by_id) == 40


def as_f32(x):
    """Every number as the f32 that hierrel stores (JSON text of one f32 may differ)."""
    if isinstance(x, dict):
        return {k: as_f32(v) for k, v in x.items()}
    if isinstance(x, list):
        return [as_f32(v) for v in x]
    if isinstance(x, float):
        return float(np.float32(x))
    return x


def test_export_import_keeps_every_object_and_field(hierrel, bedrooms, tmp_path):
    d, s = featured_set(bedrooms, tmp_path)
    s["scenes"][5]["ceiling_height"] = 3.25
    s["scenes"][6]["split"] = "val"
    s["scenes"][7]["objects"][0]["model_id"] = "7e101ef3-7722-4af8-90d5-7c562834fabd"
    (d / "scenes.json").write_text(json.dumps(s))
    out = tmp_path / "atiss"
    hierrel("data", "export-atiss", d, "--out", out)
    p = hierrel("data", "import-atiss", out, "--room", "bedroom", "--out", tmp_path / "back")
    assert "40 rooms kept, 0 skipped" in p.stdout, p.stdout
    back = load_set(tmp_path / "back")
    assert back["feature_source"] == {"kind": "external"}
    assert len(back["scenes"]) == len(s["scenes"])
    want = {r["id"]: r for r in s["scenes"]}
    for r in back["scenes"]:
        assert as_f32(r) == as_f32(want[r["id"]]), r["id"]
    assert any(r["doors"] for r in back["scenes"])
    # Exporting again into the same folder is allowed; a folder with other files is not.
    hierrel("data", "export-atiss", d, "--out", out)
    (out / "notes.txt").write_text("mine")
    p = hierrel("data", "export-atiss", d, "--out", out, check=False)
    assert p.returncode == 1 and "notes.txt" in p.stderr
    # Another split CSV decides which rooms exist and where (ATISS: rooms it does not
    # list are never loaded).
    rows = (out / "dataset_splits.csv").read_text().splitlines()
    other = tmp_path / "other.csv"
    other.write_text("\n".join([rows[0].split(",")[0] + ",test"] + rows[2:]) + "\n")
    p = hierrel("data", "import-atiss", out, "--splits", other, "--room", "bedroom", "--out", tmp_path / "b2")
    assert "39 rooms kept, 1 skipped" in p.stdout and "split" in p.stderr
    b2 = {r["id"]: r for r in load_set(tmp_path / "b2")["scenes"]}
    assert b2[s["scenes"][0]["id"]]["split"] == "test"


# ---------------------------------------------------------------------------
# `data import-front` on 3D-FRONT / 3D-FUTURE fixtures in their real shapes: which
# rooms ATISS's rules keep, which they drop and why (issue 17, import-front items).

FUTURE_MODELS = {
    "bed": ("King-size Bed", (2.0, 1.0, 2.2)),
    "ns": ("Nightstand", (0.5, 0.5, 0.4)),
    "wd": ("Wardrobe", (1.8, 2.2, 0.6)),
    "lamp": ("Floor Lamp", (0.4, 1.6, 0.4)),
    "kbed": ("Kids Bed", (1.0, 0.8, 2.0)),
    "noobj": ("Wardrobe", (1.0, 2.0, 0.6)),
}


def write_future(d):
    """A 3D-FUTURE folder: model_info.json and <model_id>/raw_model.obj (naming a
    model.mtl that is absent, CRLF ends, runs of spaces, as real files have)."""
    info = []
    for jid, (cat, (x, y, z)) in FUTURE_MODELS.items():
        (d / jid).mkdir(parents=True)
        info.append({"model_id": jid, "super-category": None, "category": cat, "style": None, "theme": None, "material": None})
        if jid == "noobj":
            continue
        lines = ["# 3D-FUTURE", "mtllib model.mtl"]
        for a, b, c in [(-x / 2, 0, -z / 2), (x / 2, 0, -z / 2), (x / 2, y, -z / 2), (-x / 2, y, z / 2), (x / 2, y, z / 2)]:
            lines.append(f"v  {a:.6e}  {b:.6e} {c:.6e}")
        lines += ["vt 0 0", "usemtl m", "f 1/1/1 2/1/1 3/1/1", "f 3/1/1 4/1/1 5/1/1"]
        (d / jid / "raw_model.obj").write_bytes(("\r\n".join(lines) + "\r\n").encode())
    (d / "model_info.json").write_text(json.dumps(info))


def child(ref, k, pos, scale=(1, 1, 1)):
    return {"ref": ref, "instanceid": f"furniture/{k}", "pos": list(pos), "rot": [0, 0, 0, 1], "scale": list(scale)}


def front_room(kind, inst, children):
    floor = {"ref": "floor", "instanceid": "mesh/0", "pos": [0, 0, 0], "rot": [0, 0, 0, 1], "scale": [1, 1, 1]}
    return {"type": kind, "instanceid": inst, "size": 16.0, "pos": [0, 0, 0], "rot": [0, 0, 0, 1], "scale": [1, 1, 1], "children": [floor] + children}


def bedroom(extra=()):
    return [child("f-bed", 0, (1.5, 0, 2)), child("f-ns", 1, (0.3, 0, 0.5)), child("f-wd", 2, (2, 0, 3.6))] + list(extra)


def write_house(d, name, rooms):
    furniture = [{"uid": f"f-{j}", "jid": j, "aid": [], "title": "", "valid": True} for j in FUTURE_MODELS]
    floor = {"uid": "floor", "jid": "", "type": "Floor", "xyz": [0, 0, 0, 4, 0, 0, 4, 0, 4, 0, 0, 4],
             "normal": [0, 1, 0] * 4, "uv": [0, 0, 1, 0, 1, 1, 0, 1], "faces": [0, 2, 1, 0, 3, 2], "material": "m"}
    doc = {"uid": "house-uid", "jobid": "j", "furniture": furniture, "mesh": [floor], "material": [],
           "scene": {"ref": "-1", "pos": [0, 0, 0], "rot": [0, 0, 0, 1], "scale": [1, 1, 1], "room": rooms}}
    d.mkdir(parents=True, exist_ok=True)
    (d / name).write_text(json.dumps(doc))


def front_fixture(tmp_path):
    scenes, future = tmp_path / "3D-FRONT", tmp_path / "3D-FUTURE-model"
    write_future(future)
    write_house(scenes, "a.json", [
        front_room("MasterBedroom", "MasterBedroom-1", bedroom()),
        front_room("Bedroom", "Bedroom-2", bedroom([child("f-lamp", 3, (1, 0, 1))])),             # unmapped
        front_room("Bedroom", "Bedroom-3", bedroom([{"ref": "f-ns", "pos": [1, 0], "rot": [0, 0, 0, 1], "scale": [1, 1, 1]}])),  # malformed
        front_room("SecondBedroom", "SecondBedroom-4", bedroom([child("f-noobj", 3, (1, 0, 1))])),  # no raw_model.obj
        front_room("Bedroom", "Bedroom-5", bedroom([child("f-wd", 3, (1, 1.9, 1))])),               # top at 4.1 m
        front_room("KidsRoom", "KidsRoom-6", [child("f-kbed", 0, (1, 0, 2)), child("f-ns", 1, (0.3, 0, 0.5)), child("f-wd", 2, (2, 0, 3.6))]),
        front_room("Bedroom", "Bedroom-7", [child("f-kbed", 0, (1, 0, 2)), child("f-ns", 1, (0.3, 0, 0.5)), child("f-wd", 2, (2, 0, 3.6))]),
    ])
    write_house(scenes, "b.json", [front_room("MasterBedroom", "MasterBedroom-1", bedroom())])          # duplicate
    return scenes, future


def test_import_front_keeps_atiss_rooms_and_counts_reasons(hierrel, tmp_path):
    scenes, future = front_fixture(tmp_path)
    out = tmp_path / "out"
    p = hierrel("data", "import-front", "--scenes", scenes, "--future", future, "--room", "bedroom", "--out", out)
    assert "2 scene files, 7 bedroom rooms seen: 2 kept, 5 rejected" in p.stdout, p.stdout
    assert "rejected by reason: malformed 1, duplicate 1, unmapped_category 1, missing_model 1, height 1" in p.stdout, p.stdout
    s = load_set(out)
    assert sorted(r["id"] for r in s["scenes"]) == ["a_Bedroom-7", "a_MasterBedroom-1"]
    # Without --splits the split is drawn by --test-fraction, as before.
    assert all(r["split"] in ("train", "test") for r in s["scenes"])
    # The malformed entry names the file, the room and the field; the house's other rooms are kept.
    line = next(ln for ln in p.stderr.splitlines() if "a_Bedroom-3" in ln)
    assert "a.json" in line and "malformed" in line and "scene.room[2].children[4].pos" in line, line
    assert any("b_MasterBedroom-1" in ln and "duplicate" in ln and "a.json" in ln for ln in p.stderr.splitlines()), p.stderr
    assert any("noobj" in ln and "raw_model.obj" in ln for ln in p.stderr.splitlines()), p.stderr
    assert "KidsRoom-6" not in p.stderr


def test_import_front_with_the_atiss_lists(hierrel, tmp_path):
    scenes, future = front_fixture(tmp_path)
    (tmp_path / "splits.csv").write_text("MasterBedroom-1,val\nBedroom-7,test\nBedroom-9,train\n")
    (tmp_path / "invalid.txt").write_text("Bedroom-2\n")
    (tmp_path / "black.txt").write_text("kbed\n")
    out = tmp_path / "out"
    p = hierrel("data", "import-front", "--scenes", scenes, "--future", future, "--room", "bedroom", "--out", out,
                "--splits", tmp_path / "splits.csv")
    s = load_set(out)
    assert {r["id"]: r["split"] for r in s["scenes"]} == {"a_MasterBedroom-1": "val", "a_Bedroom-7": "test"}
    assert "splits (from the split file): val 1, test 1" in p.stdout, p.stdout
    # Rooms that fail no filter but are not listed are dropped; listed rooms are
    # filtered as before (Bedroom-2 stays unmapped).
    p = hierrel("data", "import-front", "--scenes", scenes, "--future", future, "--room", "bedroom", "--out", out,
                "--invalid-rooms", tmp_path / "invalid.txt", "--blacklist", tmp_path / "black.txt")
    s = load_set(out)
    assert [r["id"] for r in s["scenes"]] == ["a_MasterBedroom-1"]
    assert "blacklisted 1" in p.stdout and "unmapped_category 1" in p.stdout, p.stdout
    # A room in two splits is refused, naming the file and the lines.
    (tmp_path / "splits.csv").write_text("MasterBedroom-1,train\nMasterBedroom-1,test\n")
    p = hierrel("data", "import-front", "--scenes", scenes, "--future", future, "--room", "bedroom", "--out", out,
                "--splits", tmp_path / "splits.csv", check=False)
    assert p.returncode == 1 and "splits.csv" in p.stderr and "line 2" in p.stderr, p.stderr


def test_import_front_box_cache_rereads_only_what_changed(hierrel, tmp_path):
    scenes, future = front_fixture(tmp_path)
    args = ("data", "import-front", "--scenes", scenes, "--future", future, "--room", "bedroom", "--out", tmp_path / "out")
    p = hierrel(*args)
    assert "3D-FUTURE boxes: 4 read, 0 from the cache" in p.stdout, p.stdout
    assert (future / ".hierrel-box-cache.json").is_file()
    first = load_set(tmp_path / "out")
    p = hierrel(*args)
    assert "3D-FUTURE boxes: 0 read, 4 from the cache" in p.stdout, p.stdout
    assert load_set(tmp_path / "out") == first
    # A changed OBJ is read again; a corrupt cache is ignored and rebuilt.
    obj = future / "wd" / "raw_model.obj"
    obj.write_bytes(obj.read_bytes().replace(b"2.200000e+00", b"2.400000e+00"))
    os.utime(obj, (1_000_000, 1_000_000))
    p = hierrel(*args)
    assert "3D-FUTURE boxes: 1 read, 3 from the cache" in p.stdout, p.stdout
    wd = [o for o in load_set(tmp_path / "out")["scenes"][0]["objects"] if o["class"] == "wardrobe"][0]
    assert abs(wd["size"][1] - 1.2) < 1e-6
    (future / ".hierrel-box-cache.json").write_text('{"format": "hierrel.box_cache", "version": 1, "models": {"wd": {"size": 1')
    p = hierrel(*args)
    assert "4 read, 0 from the cache" in p.stdout and "box cache ignored" in p.stderr, p.stdout + p.stderr
    json.loads((future / ".hierrel-box-cache.json").read_text())
