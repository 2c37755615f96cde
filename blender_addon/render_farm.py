"""Headless renders of hierrel scenes with Blender, for evaluation images and people.

Per scene it writes ``<out>/fid/<id>.png`` — the FID protocol view: 256², orthographic
from above (camera at 4 m), ±3.1 m (bedroom) or ±6.2 m (living/dining) around the
floor's centre, white background, no floor, every object a flat box in its class
colour (the palette of ``hierrel render``, class_colors.json), higher tops over lower —
and ``<out>/view/<id>.png``, a perspective view for people (floor, walls cut low,
boxes or the rooms' .glb meshes; Workbench by default, Cycles on request).
Deterministic: no random sampling in Workbench, fixed seed and samples in Cycles.

    blender -b --factory-startup --python-exit-code 1 -P render_farm.py -- \\
        --scenes DIR --out DIR [--views fid,view] [--engine workbench|cycles] \\
        [--samples 32] [--shard I/N] [--glb DIR]
    python render_farm.py --scenes DIR --out DIR ...        # with the bpy module

``--shard I/N`` renders the scenes whose index (sorted by id) is I modulo N; scenes
whose images all exist are skipped (resume). One progress line per scene and a
summary at the end; the exit code is 1 when any scene failed.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import math
import sys
import time
from pathlib import Path

import bpy

HERE = Path(__file__).resolve().parent
_PALETTE_FILE = json.loads((HERE / "class_colors.json").read_text())
PALETTE = _PALETTE_FILE["colors"]
ROOM_INFO = _PALETTE_FILE["room_info"]
# names.py beside this script: room ids to file names, the engine's rule.
_spec = importlib.util.spec_from_file_location("hierrel_names", HERE / "names.py")
if _spec is None or _spec.loader is None:
    raise ImportError(f"{HERE / 'names.py'}: missing beside render_farm.py")
_names = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_names)
file_stem = _names.file_stem


def srgb_to_linear(c: float) -> float:
    return c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4


def load_rooms(folder: Path) -> list[dict]:
    """Every room of the scene and scene-set files in `folder` (sorted by id)."""
    rooms = []
    files = sorted(folder.glob("*.json")) if folder.is_dir() else [folder]
    for f in files:
        try:
            doc = json.loads(f.read_text())
        except (OSError, json.JSONDecodeError) as e:
            raise SystemExit(f"error: {f}: not a readable scene file ({e})")
        fmt = doc.get("format")
        if fmt == "hierrel.scene_set":
            rooms.extend(doc["scenes"])
        elif fmt == "hierrel.scene":
            rooms.append(doc)
    rooms.sort(key=lambda r: r["id"])
    return rooms


def reset() -> bpy.types.Scene:
    bpy.ops.wm.read_factory_settings(use_empty=True)
    return bpy.context.scene


def material(name: str, rgb) -> bpy.types.Material:
    m = bpy.data.materials.get(name) or bpy.data.materials.new(name)
    lin = [srgb_to_linear(c / 255) for c in rgb] + [1.0]
    m.diffuse_color = lin
    m.use_nodes = True
    bsdf = m.node_tree.nodes.get("Principled BSDF")
    if bsdf is not None:
        bsdf.inputs["Base Color"].default_value = lin
        bsdf.inputs["Roughness"].default_value = 0.8
    return m


def add_box(name, size, position, yaw, mat):
    """A box with half-extents `size` at scene `position` (Y-up) turned by `yaw`."""
    mesh = bpy.data.meshes.new(name)
    sx, sy, sz = size
    v = [(x * sx, y * sz, z * sy) for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]
    f = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    mesh.from_pydata(v, [], f)
    mesh.materials.append(mat)
    o = bpy.data.objects.new(name, mesh)
    x, y, z = position
    o.location = (x, -z, y)
    o.rotation_euler = (0.0, 0.0, yaw)
    bpy.context.scene.collection.objects.link(o)
    return o


def floor_bounds(room):
    pts = [p for poly in room["floor"]["polygons"] for p in poly]
    xs, zs = [p[0] for p in pts], [p[1] for p in pts]
    return min(xs), max(xs), min(zs), max(zs)


def half_extent(room_type: str) -> float:
    """Half-extent of the FID-protocol orthographic view, metres (hierrel's own)."""
    return ROOM_INFO[room_type]["render_half_extent"]


def render_fid(room, path: Path):
    scene = reset()
    x0, x1, z0, z1 = floor_bounds(room)
    cx, cz = (x0 + x1) / 2, (z0 + z1) / 2
    for i, o in enumerate(room["objects"]):
        top = o["position"][1] + o["size"][1]
        b = add_box(f"{i:02}-{o['class']}", o["size"], o["position"], o["yaw"], material(o["class"], PALETTE.get(o["class"], [128, 128, 128])))
        # Higher tops drawn over lower ones: flatten every box to a sliver at its top height.
        b.scale.z = 1e-3
        b.location.z = top
    cam = bpy.data.objects.new("camera", bpy.data.cameras.new("camera"))
    cam.data.type = "ORTHO"
    cam.data.ortho_scale = 2 * half_extent(room["room_type"])
    cam.data.clip_end = 100.0
    cam.location = (cx, -cz, 4.0)
    scene.collection.objects.link(cam)
    scene.camera = cam
    scene.render.engine = "BLENDER_WORKBENCH"
    scene.display.shading.light = "FLAT"
    scene.display.shading.color_type = "MATERIAL"
    world = bpy.data.worlds.new("white")
    world.color = (1.0, 1.0, 1.0)  # Workbench renders show the world colour as background
    scene.world = world
    scene.display.render_aa = "OFF"
    scene.view_settings.view_transform = "Standard"
    scene.render.resolution_x = scene.render.resolution_y = 256
    scene.render.resolution_percentage = 100
    write(scene, path)


def render_view(room, path: Path, engine: str, samples: int, glb: Path | None):
    scene = reset()
    x0, x1, z0, z1 = floor_bounds(room)
    cx, cz = (x0 + x1) / 2, (z0 + z1) / 2
    if glb is not None and glb.is_file():
        bpy.ops.import_scene.gltf(filepath=str(glb))
        for o in scene.objects:
            if o.name.split(".")[0] == "walls":
                o.scale.z *= 0.15  # walls cut low, so the camera sees into the room
    else:
        for poly in room["floor"]["polygons"]:
            mesh = bpy.data.meshes.new("floor")
            mesh.from_pydata([(x, -z, 0.0) for x, z in poly], [], [list(range(len(poly)))])
            mesh.materials.append(material("floor", [158, 133, 107]))
            ob = bpy.data.objects.new("floor", mesh)
            scene.collection.objects.link(ob)
        for i, o in enumerate(room["objects"]):
            add_box(f"{i:02}-{o['class']}", o["size"], o["position"], o["yaw"], material(o["class"], PALETTE.get(o["class"], [128, 128, 128])))
    span = max(x1 - x0, z1 - z0, 2.0)
    cam = bpy.data.objects.new("camera", bpy.data.cameras.new("camera"))
    cam.data.lens = 26
    cam.location = (cx + 0.45 * span, -cz - 0.7 * span, 0.75 * span)
    direction = (cx - cam.location.x, -cz - cam.location.y, 0.3 - cam.location.z)
    cam.rotation_euler = (math.atan2(math.hypot(direction[0], direction[1]), -direction[2]), 0.0,
                          math.atan2(direction[1], direction[0]) - math.pi / 2)
    scene.collection.objects.link(cam)
    scene.camera = cam
    sun = bpy.data.objects.new("sun", bpy.data.lights.new("sun", "SUN"))
    sun.data.energy = 3.0
    sun.rotation_euler = (0.6, 0.2, 0.8)
    scene.collection.objects.link(sun)
    world = bpy.data.worlds.new("world")
    world.color = (0.85, 0.85, 0.85)
    scene.world = world
    if engine == "cycles":
        scene.render.engine = "CYCLES"
        scene.cycles.device = "CPU"
        scene.cycles.samples = samples
        scene.cycles.seed = 0
        scene.cycles.use_denoising = False
    else:
        scene.render.engine = "BLENDER_WORKBENCH"
        scene.display.shading.light = "STUDIO"
        scene.display.shading.color_type = "MATERIAL"
        scene.display.shading.show_shadows = True
    scene.view_settings.view_transform = "Standard"
    scene.render.resolution_x, scene.render.resolution_y = 640, 480
    scene.render.resolution_percentage = 100
    write(scene, path)


def write(scene, path: Path):
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.tmp.png")
    scene.render.filepath = str(tmp)
    scene.render.image_settings.file_format = "PNG"
    scene.render.image_settings.color_mode = "RGB"
    bpy.ops.render.render(write_still=True)
    tmp.replace(path)  # atomic: a killed render never leaves a partial image behind


def parse(argv):
    p = argparse.ArgumentParser(prog="render_farm.py", description=__doc__.split("\n\n")[0])
    p.add_argument("--scenes", type=Path, required=True)
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--views", default="fid,view")
    p.add_argument("--engine", choices=["workbench", "cycles"], default="workbench")
    p.add_argument("--samples", type=int, default=32)
    p.add_argument("--shard", default="0/1")
    p.add_argument("--glb", type=Path, default=None, help="folder of <id>.glb rooms (hierrel export) for the view")
    a = p.parse_args(argv)
    try:
        i, n = (int(v) for v in a.shard.split("/"))
        assert 0 <= i < n
    except (ValueError, AssertionError):
        p.error(f"--shard: expected I/N with 0 ≤ I < N, found '{a.shard}'")
    a.shard = (i, n)
    a.views = [v for v in a.views.split(",") if v]
    bad = [v for v in a.views if v not in ("fid", "view")]
    if bad:
        p.error(f"--views: expected fid and/or view, found {bad}")
    return a


def main(argv) -> int:
    a = parse(argv)
    rooms = load_rooms(a.scenes)
    i, n = a.shard
    mine = [r for k, r in enumerate(rooms) if k % n == i]
    done = skipped = failed = 0
    t0 = time.time()
    for k, room in enumerate(mine, 1):
        stem = file_stem(room["id"])
        outs = {v: a.out / v / f"{stem}.png" for v in a.views}
        if all(p.exists() for p in outs.values()):
            skipped += 1
            print(f"[{k}/{len(mine)}] {room['id']}: done before, skipped", flush=True)
            continue
        ts = time.time()
        try:
            if "fid" in outs:
                render_fid(room, outs["fid"])
            if "view" in outs:
                glb = a.glb / f"{stem}.glb" if a.glb else None
                render_view(room, outs["view"], a.engine, a.samples, glb)
            done += 1
            print(f"[{k}/{len(mine)}] {room['id']}: {time.time() - ts:.2f} s", flush=True)
        except Exception as e:  # one broken scene must not stop the shard
            failed += 1
            print(f"[{k}/{len(mine)}] {room['id']}: FAILED: {e}", flush=True)
    dt = time.time() - t0
    rate = done * 60.0 / dt if dt > 0 else 0.0
    print(f"summary: shard {i}/{n}, {done} rendered, {skipped} skipped, {failed} failed, "
          f"{dt:.1f} s ({rate:.1f} scenes/min, views: {','.join(a.views)}, engine {a.engine})", flush=True)
    return 1 if failed else 0


if __name__ == "__main__":
    args = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else sys.argv[1:]
    code = main(args)
    sys.exit(code)
