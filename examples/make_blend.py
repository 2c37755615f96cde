"""Collects exported rooms (.glb from `hierrel export`) into one .blend: a collection
per room, laid out on a grid, with a sun and a camera over the first room.

    .venv/bin/python examples/make_blend.py GLB_DIR OUT.blend
"""

import math
import sys
from pathlib import Path

import bpy


def main(glb_dir: Path, out: Path) -> None:
    bpy.ops.wm.read_factory_settings(use_empty=True)
    files = sorted(glb_dir.glob("*.glb"))
    if not files:
        raise SystemExit(f"error: {glb_dir}: no .glb rooms")
    cols = math.ceil(math.sqrt(len(files)))
    for k, f in enumerate(files):
        col = bpy.data.collections.new(f"HierRel {f.stem}")
        bpy.context.scene.collection.children.link(col)
        before = set(bpy.data.objects)
        bpy.ops.import_scene.gltf(filepath=str(f))
        for o in set(bpy.data.objects) - before:
            for c in list(o.users_collection):
                c.objects.unlink(o)
            col.objects.link(o)
            if o.parent is None:
                o.location.x += (k % cols) * 14.0
                o.location.y -= (k // cols) * 14.0
    sun = bpy.data.objects.new("sun", bpy.data.lights.new("sun", "SUN"))
    sun.rotation_euler = (0.6, 0.2, 0.8)
    bpy.context.scene.collection.objects.link(sun)
    cam = bpy.data.objects.new("camera", bpy.data.cameras.new("camera"))
    cam.location = (5.0, -7.0, 6.0)
    cam.rotation_euler = (math.radians(55), 0.0, math.radians(35))
    bpy.context.scene.collection.objects.link(cam)
    bpy.context.scene.camera = cam
    out.parent.mkdir(parents=True, exist_ok=True)
    bpy.ops.wm.save_as_mainfile(filepath=str(out.resolve()))
    print(f"make_blend: {len(files)} rooms -> {out}")


if __name__ == "__main__":
    main(Path(sys.argv[1]), Path(sys.argv[2]))
