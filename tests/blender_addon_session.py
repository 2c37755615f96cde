"""Runs inside a bpy interpreter (subprocess of test_blender_addon.py): installs the
built extension zip, drives Generate / Rearrange / Complete through the worker,
checks the objects and undo, and prints a JSON report line."""

import json
import sys

import bpy

zip_path, model, floor_model = sys.argv[1], sys.argv[2], sys.argv[3]
report = {}
bpy.ops.wm.read_factory_settings(use_empty=True)
r = bpy.ops.extensions.package_install_files(filepath=zip_path, repo="user_default", enable_on_install=True)
report["install"] = list(r)
report["registered"] = hasattr(bpy.ops.hierrel, "generate") and hasattr(bpy.types.Scene, "hierrel")
s = bpy.context.scene.hierrel
s.room_type, s.model, s.seed, s.candidates, s.steps = "bedroom", model, 3, 2, 10


def rooms():
    return [c for c in bpy.data.collections if "hierrel_scene" in c]


def furniture(col):
    return [o for o in col.objects if o.get("hierrel_index") is not None]


before_objects = set(bpy.data.objects)
report["generate"] = list(bpy.ops.hierrel.generate())
cols = rooms()
report["rooms"] = len(cols)
col = cols[0]
doc = json.loads(col["hierrel_scene"])
report["objects_match"] = len(furniture(col)) == len(doc["objects"])
report["props"] = all(o.get("class") == doc["objects"][o["hierrel_index"]]["class"] and "model_id" in o for o in furniture(col))
report["materials"] = all(len(o.data.materials) > 0 for o in furniture(col))
report["floor_walls"] = sorted(o.name.split(".")[0] for o in col.objects if o.name.split(".")[0] in ("floor", "walls"))
# Undo: `ed.undo` needs a window, which headless Blender has not; what one undo
# step relies on is checked instead: the operators register with UNDO, and every
# object Generate made lives in the room collections it made.
report["undo_flags"] = all("UNDO" in getattr(bpy.types, n).bl_options
                           for n in ("HIERREL_OT_generate", "HIERREL_OT_rearrange", "HIERREL_OT_complete"))
made = set(bpy.data.objects) - before_objects
report["confined"] = all(any(c in cols for c in o.users_collection) for o in made) and len(made) > 0

# Generate on an L-shaped floor mesh (the footprint is the floor plan).
verts = [(0, 0, 0), (4, 0, 0), (4, 2, 0), (2, 2, 0), (2, 4, 0), (0, 4, 0)]
mesh = bpy.data.meshes.new("L")
mesh.from_pydata(verts, [], [[0, 1, 2, 3], [0, 3, 4, 5]])
floor = bpy.data.objects.new("L-floor", mesh)
bpy.context.scene.collection.objects.link(floor)
floor.location = (10, 10, 0)
for o in bpy.context.scene.objects:
    o.select_set(False)
floor.select_set(True)
bpy.context.view_layer.objects.active = floor
s.model, s.candidates = floor_model, 1
before = set(rooms())
report["generate_floor"] = list(bpy.ops.hierrel.generate())
lcol = next(c for c in rooms() if c not in before)
poly = json.loads(lcol["hierrel_scene"])["floor"]["polygons"][0]
report["l_floor"] = sorted((round(x, 3), round(z, 3)) for x, z in poly)
report["l_offset"] = list(lcol["hierrel_offset"])

# Rearrange two objects of the first unconditional room.
s.model = model
col = next(c for c in rooms() if c is not lcol)
objs = sorted(furniture(col), key=lambda o: o["hierrel_index"])[:2]
for o in bpy.context.scene.objects:
    o.select_set(False)
for o in objs:
    o.select_set(True)
bpy.context.view_layer.objects.active = objs[0]
classes = [o["class"] for o in objs]
old = json.loads(col["hierrel_scene"])["objects"]
report["rearrange"] = list(bpy.ops.hierrel.rearrange())
new = json.loads(col["hierrel_scene"])["objects"]
report["rearrange_classes_kept"] = [new[i]["class"] for i in range(2)] == classes and len(new) == len(old)
report["rearrange_sizes_kept"] = all(new[i]["size"] == old[i]["size"] for i in range(2))
report["rearrange_moved"] = any(new[i]["position"] != old[i]["position"] for i in range(2))
report["rearrange_count"] = len(furniture(col)) == len(new)

# Complete from two kept objects.
objs = sorted(furniture(col), key=lambda o: o["hierrel_index"])[:2]
for o in bpy.context.scene.objects:
    o.select_set(False)
for o in objs:
    o.select_set(True)
kept = [json.loads(col["hierrel_scene"])["objects"][o["hierrel_index"]] for o in objs]
report["complete"] = list(bpy.ops.hierrel.complete())
done = json.loads(col["hierrel_scene"])["objects"]
report["complete_kept"] = done[:2] == kept
report["complete_count"] = len(furniture(col)) == len(done)

# The modal path (a button press) needs a window; its logic runs here on fake
# context/event objects against a real worker job: a timer tick keeps it running,
# Esc terminates the worker process.
import types
from bl_ext.user_default.hierrel import backend, operators

fake_wm = types.SimpleNamespace(event_timer_remove=lambda t: None, progress_end=lambda: None,
                                progress_update=lambda v: None)
fake_ctx = types.SimpleNamespace(window_manager=fake_wm,
                                 workspace=types.SimpleNamespace(status_text_set=lambda t: None))
job = backend.Job(binary=backend.find_binary(""), generate_args=["--model", model, "--count", "64", "--sampler", "ddpm"])
reports = []
op = types.SimpleNamespace(_job=job, _timer=None, report=lambda kind, msg: reports.append(msg))
op._end = lambda ctx: operators._JobOperator._end(op, ctx)
tick = operators._JobOperator.modal(op, fake_ctx, types.SimpleNamespace(type="TIMER"))
report["modal_tick"] = sorted(tick)
proc = job.proc
report["modal_esc"] = sorted(operators._JobOperator.modal(op, fake_ctx, types.SimpleNamespace(type="ESC")))
report["worker_terminated"] = proc.poll() is not None
report["modal_other"] = sorted(operators._JobOperator.modal(
    types.SimpleNamespace(_job=None), fake_ctx, types.SimpleNamespace(type="MOUSEMOVE")))

# The "Keep physical" checkbox and its weight reach the worker's command line.
settings = bpy.context.scene.hierrel
report["physical_default"] = settings.physical
on = operators._common_args(settings, "m", 1, 0)
settings.physical = False
off = operators._common_args(settings, "m", 1, 0)
settings.physical = True
report["guidance_on"] = on[on.index("--guidance") + 1] if "--guidance" in on else None
report["guidance_off"] = off[off.index("--guidance") + 1] if "--guidance" in off else None
report["guidance_weight"] = on[on.index("--collision-weight") + 1] if "--collision-weight" in on else None

# A missing worker is reported, never a crash.
prefs = bpy.context.preferences.addons["bl_ext.user_default.hierrel"].preferences
prefs.worker_path = "/nonexistent/hierrel"
try:
    report["missing_worker"] = list(bpy.ops.hierrel.generate())
except RuntimeError as e:  # bpy raises the operator's ERROR report as RuntimeError
    report["missing_worker"] = str(e)
print("REPORT" + json.dumps(report))
