"""Mesh library, retrieval and glTF export, checked by importing into Blender (bpy)."""

import json
import subprocess
import sys
import textwrap
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

BPY_CHECK = textwrap.dedent(
    """
    import bpy, json, sys, mathutils
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.import_scene.gltf(filepath=sys.argv[1])
    out = {}
    for o in bpy.context.scene.objects:
        if o.type != 'MESH':
            continue
        pts = [o.matrix_world @ mathutils.Vector(c) for c in o.bound_box]
        lo = [min(p[k] for p in pts) for k in range(3)]
        hi = [max(p[k] for p in pts) for k in range(3)]
        out[o.name] = {"lo": lo, "hi": hi, "class": o.get("class"), "model_id": o.get("model_id")}
    print("RESULT" + json.dumps(out))
    """
)


def bpy_import(glb):
    p = subprocess.run([sys.executable, "-c", BPY_CHECK, str(glb)], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr[-2000:]
    line = next(ln for ln in p.stdout.splitlines() if ln.startswith("RESULT"))
    return json.loads(line[len("RESULT"):])


def test_library_build_is_deterministic(hierrel, tmp_path):
    hierrel("library", "build", "--out", tmp_path / "a")
    hierrel("library", "build", "--out", tmp_path / "b")
    a = (tmp_path / "a" / "index.json").read_bytes()
    assert a == (tmp_path / "b" / "index.json").read_bytes()
    assert a == (ROOT / "assets" / "library" / "index.json").read_bytes(), "assets/library is stale: run `hierrel library build`"
    index = json.loads(a)
    assert index["format"] == "hierrel.library" and len(index["models"]) >= 68
    for m in index["models"][:5]:
        assert (tmp_path / "a" / m["file"]).read_bytes() == (ROOT / "assets" / "library" / m["file"]).read_bytes()


def test_export_imports_into_blender_with_boxes_in_place(hierrel, tmp_path):
    d = tmp_path / "rooms"
    hierrel("data", "synth", "--room", "livingroom", "--count", "6", "--seed", "8", "--out", d)
    s = json.loads((d / "scenes.json").read_text())
    assert s["feature_source"] == {"kind": "mesh_library", "library": "hierrel-procedural-v1"}
    k, room = max(enumerate(s["scenes"]), key=lambda kv: len(kv[1]["objects"]))
    hierrel("export", d, "--index", str(k), "--out", tmp_path / "room.glb", "--library", ROOT / "assets" / "library")
    objs = bpy_import(tmp_path / "room.glb")
    assert "floor" in objs and "walls" in objs
    for i, o in enumerate(room["objects"]):
        name = f"{i:02}-{o['class']}"
        got = objs[name]
        assert got["class"] == o["class"] and got["model_id"] == o["model_id"]
        # glTF y-up becomes Blender z-up: (x, y, z) -> (x, -z, y).
        (px, py, pz), (_sx, sy, _sz) = o["position"], o["size"]
        assert abs(got["lo"][2] - (py - sy)) < 2e-3 and abs(got["hi"][2] - (py + sy)) < 2e-3, (name, got)
        cx, cy = (got["lo"][0] + got["hi"][0]) / 2, (got["lo"][1] + got["hi"][1]) / 2
        assert abs(cx - px) < 0.02 and abs(cy + pz) < 0.02, (name, got, o["position"])


def test_export_errors_and_fallbacks(hierrel, bedrooms, tmp_path):
    p = hierrel("export", bedrooms, "--index", "500", "--out", tmp_path / "x.glb", check=False)
    assert p.returncode == 1 and "--index 500" in p.stderr
    p = hierrel("export", bedrooms, "--library", tmp_path / "nolib", "--out", tmp_path / "x.glb", check=False)
    assert p.returncode == 1 and "index.json" in p.stderr
    # A library without beds: beds fall back to boxes with a warning, no crash.
    lib = tmp_path / "nobeds"
    hierrel("library", "build", "--out", lib)
    index = json.loads((lib / "index.json").read_text())
    index["models"] = [m for m in index["models"] if not m["class"].endswith("_bed")]
    (lib / "index.json").write_text(json.dumps(index))
    p = hierrel("export", bedrooms, "--library", lib, "--out", tmp_path / "b.glb")
    assert "drawn as a box" in p.stderr
    assert (tmp_path / "b.glb").read_bytes()[:4] == b"glTF"
