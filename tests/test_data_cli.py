"""End-to-end tests of the data commands against numpy, the reference reader and
writer of the ATISS/DiffuScene files."""

import json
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
    z = np.load(out / room["id"] / "boxes.npz")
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


def test_venv_has_torch_and_bpy():
    import torch

    assert torch.__version__.startswith("2.13.0")
    import bpy

    assert bpy.app.version[0] == 5
