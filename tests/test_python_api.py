"""The `hierrel` Python package (pyo3): numpy views, errors, and living beside bpy."""

import json
import math
import subprocess
import sys

import numpy as np
import pytest

import hierrel


def test_synthesize_and_numpy_views():
    rooms = hierrel.synthesize("livingroom", 5, seed=3)
    assert len(rooms) == 5 and all(r.room_type == "livingroom" for r in rooms)
    r = rooms[0]
    n = len(r)
    assert r.positions.shape == (n, 3) and r.positions.dtype == np.float32
    assert r.sizes.shape == (n, 3) and (r.sizes > 0).all()
    assert r.yaws.shape == (n,)
    assert r.features.shape == (n, 32)
    assert all(m.startswith("hp-") for m in r.model_ids)
    assert r.collisions() == []
    assert set(r.classes) <= set(hierrel.classes("livingroom"))
    # Deterministic by seed, and the same rooms as the CLI writes.
    again = hierrel.synthesize("livingroom", 5, seed=3)
    assert [x.to_json() for x in again] == [x.to_json() for x in rooms]
    zero = hierrel.synthesize("livingroom", 1, seed=3, features="zero")[0]
    assert (zero.features == 0).all()
    np.testing.assert_array_equal(zero.positions, r.positions)


def test_json_round_trip_and_files(tmp_path):
    r = hierrel.synthesize("bedroom", 2, seed=9)
    back = hierrel.Scene.from_json(r[0].to_json())
    assert back.to_json() == r[0].to_json()
    hierrel.save_scenes(tmp_path / "set", r)
    loaded = hierrel.load_scenes(tmp_path / "set")
    assert [x.id for x in loaded] == [x.id for x in r]
    r[1].save(tmp_path / "one.json")
    assert hierrel.load_scenes(tmp_path / "one.json")[0].id == r[1].id
    assert hierrel.export_atiss(r, tmp_path / "atiss") == 2
    rooms, skipped = hierrel.import_atiss(tmp_path / "atiss", "bedroom")
    assert len(rooms) == 2 and skipped == []


def test_errors_carry_the_engine_message(tmp_path):
    bad = json.loads(hierrel.synthesize("bedroom", 1)[0].to_json())
    bad["objects"][0]["size"][1] = -1.0
    with pytest.raises(hierrel.HierrelError, match=r"objects\[0\]\.size"):
        hierrel.Scene.from_json(json.dumps(bad))
    (tmp_path / "t.json").write_text("{\"format\": \"hierrel.scene\", \"vers")
    with pytest.raises(hierrel.HierrelError, match="t.json: not valid JSON"):
        hierrel.load_scenes(tmp_path / "t.json")
    with pytest.raises(ValueError, match="kitchen"):
        hierrel.synthesize("kitchen", 1)
    with pytest.raises(ValueError, match="test_fraction"):
        hierrel.synthesize("bedroom", 1, test_fraction=2.0)
    with pytest.raises(hierrel.HierrelError, match="index.json"):
        hierrel.Library.open(tmp_path)
    lib = hierrel.Library.procedural()
    with pytest.raises(ValueError, match="32 values"):
        lib.retrieve("sofa", np.zeros(5, dtype=np.float32))
    with pytest.raises(ValueError, match="kind"):
        hierrel.extract_triplets(hierrel.synthesize("bedroom", 1)[0]).triangles("o3o")


def test_triplets_retrieval_render_export(tmp_path):
    r = max(hierrel.synthesize("diningroom", 8, seed=2), key=len)
    t = hierrel.extract_triplets(r)
    assert len(t.regions) >= 1
    for kind in ("o2r", "o2o", "c2c"):
        tri = t.triangles(kind)
        assert tri.shape == (t.count(kind), 3, 2)
        a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
        area = 0.5 * np.abs((b - a)[:, 0] * (c - a)[:, 1] - (b - a)[:, 1] * (c - a)[:, 0])
        assert (area >= 1e-6).all()
    lib = hierrel.Library.procedural()
    for cls, f, mid in zip(r.classes, r.features, r.model_ids):
        assert lib.retrieve(cls, f) == mid
    assert lib.retrieve("spaceship", r.features[0]) is None
    img = r.render()
    assert img.shape == (256, 256, 3) and img.dtype == np.uint8 and (img != 255).any()
    assert r.render("view", 300).shape[0] == 300
    used = lib.export_glb(r, tmp_path / "room.glb")
    assert used == r.model_ids
    assert (tmp_path / "room.glb").read_bytes()[:4] == b"glTF"


@pytest.mark.parametrize("order", ["hierrel, bpy", "bpy, hierrel", "torch, hierrel, bpy", "bpy, torch, hierrel"])
def test_imports_beside_bpy(order, tmp_path):
    code = f"""
import {order}
import hierrel, bpy
r = hierrel.synthesize("bedroom", 1, seed=4)[0]
lib = hierrel.Library.procedural()
lib.export_glb(r, {str(tmp_path / 'r.glb')!r})
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.import_scene.gltf(filepath={str(tmp_path / 'r.glb')!r})
print("MESHES", sum(o.type == 'MESH' for o in bpy.context.scene.objects), len(r))
"""
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr[-2000:]
    line = next(ln for ln in p.stdout.splitlines() if ln.startswith("MESHES"))
    meshes, objects = map(int, line.split()[1:])
    assert meshes == objects + 2


def test_generate_and_metrics_through_the_worker(tmp_path):
    import hierrel

    # Geometric metrics in process: the data against itself scores zero.
    scenes = hierrel.synthesize("bedroom", 30, seed=4)
    m = hierrel.geometric_metrics(scenes, scenes)
    assert m["col_obj"] == 0.0 and m["d_obj"] == 0.0 and m["ckl_x100"] == 0.0
    assert m["doors_blocked"] == 0.0
    assert any(p[0] == "double_bed" for p in m["pairs"])
    with pytest.raises(hierrel.HierrelError, match="livingroom"):
        hierrel.geometric_metrics(hierrel.synthesize("livingroom", 2), scenes)
    # The settle step in process: a planted overlap is removed, a fixed object stays.
    room = scenes[0]
    s2, rep = hierrel.settle(room)
    assert rep["resolved"] and rep["max_moved_m"] < 0.01
    with pytest.raises(ValueError, match="fixed"):
        hierrel.settle(room, fixed=[False] * (len(room) + 1))
    with pytest.raises(hierrel.HierrelError, match="guidance"):
        hierrel.generate(room="bedroom", guidance="strong")
    with pytest.raises(hierrel.HierrelError, match="guidance_weight"):
        hierrel.generate(room="bedroom", guidance_weight=-1.0)
    raw = hierrel.generate(room="bedroom", count=2, seed=2, guidance="none")
    assert [s.classes for s in raw] == [s.classes for s in hierrel.generate(room="bedroom", count=2, seed=2, guidance="none")]
    # Generation with a shipped model in the worker, every task.
    g = hierrel.generate(room="bedroom", count=3, seed=2)
    assert len(g) == 3 and all(s.room_type == "bedroom" for s in g)
    again = hierrel.generate(room="bedroom", count=3, seed=2)
    assert [s.classes for s in g] == [s.classes for s in again]
    src = scenes[0]
    r = hierrel.generate(room="bedroom", count=2, rearrange=src)
    assert all(s.classes == src.classes for s in r)
    c = hierrel.generate(room="bedroom", count=2, complete=src)
    assert all(s.classes[: len(src)] == src.classes for s in c)
    f = hierrel.generate(room="bedroom", count=2, floor=src, out=tmp_path / "f")
    assert all(np.allclose(s.floor[0], src.floor[0]) for s in f)
    assert (tmp_path / "f" / "sheet.png").exists()
    # Raw floor samples keep the floor-support clamp unless asked otherwise.
    pts = np.concatenate(src.floor)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    def overshoot(r):
        c, s = np.abs(np.cos(r.yaws)), np.abs(np.sin(r.yaws))
        ext = np.stack([c * r.sizes[:, 0] + s * r.sizes[:, 2], s * r.sizes[:, 0] + c * r.sizes[:, 2]], 1)
        xz = r.positions[:, [0, 2]]
        return float(np.max(np.maximum(lo - (xz - ext), (xz + ext) - hi)))
    clamped = hierrel.generate(room="bedroom", count=4, seed=3, floor=src, guidance="none")
    assert max(overshoot(r) for r in clamped) < 2e-3
    free = hierrel.generate(room="bedroom", count=4, seed=3, floor=src, guidance="none", floor_clamp=False)
    assert len(free) == 4 and all(len(r) > 0 for r in free)
    # ... and the wall snap (the shipped floor cards list their wall classes): off, the
    # wall pieces keep the network's distances from their walls.
    unsnapped = hierrel.generate(room="bedroom", count=4, seed=3, floor=src, guidance="none", wall_snap=False)
    assert any(not np.allclose(a.positions, b.positions) for a, b in zip(clamped, unsnapped))
    # ... and the door clamp (off by default): on, fewer of these raw rooms have a piece
    # in the door's clearance (the network does not see the doors).
    def blocked(rooms):
        return hierrel.geometric_metrics(rooms, scenes)["doors_blocked"]
    eight = hierrel.generate(room="bedroom", count=8, seed=3, floor=src, guidance="none")
    cleared = hierrel.generate(room="bedroom", count=8, seed=3, floor=src, guidance="none", door_clamp=True)
    assert blocked(cleared) < blocked(eight), (blocked(cleared), blocked(eight))
    # The axis snap (default 2°, raw samples too): no yaw is left a little off square;
    # at 0 the network's own angles come back, some of them so.
    def offs(rooms):
        yaws = [o["yaw"] for r in rooms for o in json.loads(r.to_json())["objects"]]
        return [abs(y - round(y / (math.pi / 2)) * (math.pi / 2)) for y in yaws]
    assert not [d for d in offs(eight) if 1e-5 < d <= math.radians(2.0)], offs(eight)
    own = hierrel.generate(room="bedroom", count=8, seed=3, floor=src, guidance="none", axis_snap=0)
    assert [d for d in offs(own) if 1e-5 < d <= math.radians(2.0)], offs(own)
    with pytest.raises(hierrel.HierrelError, match="axis_snap"):
        hierrel.generate(room="bedroom", axis_snap=45)
    with pytest.raises(hierrel.HierrelError, match="no shipped model"):
        hierrel.generate(model="nope")
    # The full evaluation through the worker.
    res = hierrel.evaluate(g, scenes, tmp_path / "ev", geometric_only=True, reference_split="all")
    assert res["n_generated"] == 3 and (tmp_path / "ev" / "metrics.md").exists()
