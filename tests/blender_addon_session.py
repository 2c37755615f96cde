"""Runs inside a bpy interpreter (subprocess of test_blender_addon.py): installs the
built extension zip, drives Generate / Rearrange / Complete / Next Seed through the
session's one engine, checks the objects, placement and undo, the engine's life
(Esc, kill -9, unregister), the errors users meet (missing engine, an empty answer,
a floor too small) and the Check button, and prints a JSON report line.

    python blender_addon_session.py ADDON.zip MODEL FLOOR_MODEL WORKDIR
"""

import json
import os
import signal
import sys
import tempfile
import time
import types
from pathlib import Path

import bpy

zip_path, model, floor_model, workdir = sys.argv[1], sys.argv[2], sys.argv[3], Path(sys.argv[4])
report: dict = {}
bpy.ops.wm.read_factory_settings(use_empty=True)
r = bpy.ops.extensions.package_install_files(filepath=zip_path, repo="user_default", enable_on_install=True)
report["install"] = list(r)
report["registered"] = hasattr(bpy.ops.hierrel, "generate") and hasattr(bpy.types.Scene, "hierrel")
ADDON = "bl_ext.user_default.hierrel"
from bl_ext.user_default.hierrel import backend, build, operators  # noqa: E402

report["engine_module"] = backend.engine.__file__
s = bpy.context.scene.hierrel
# Defaults come from the request schema.
schema = json.loads(Path(backend.engine.__file__).with_name("request.schema.json").read_text())["properties"]
report["schema_defaults"] = (s.sampler == schema["sampler"]["default"] and s.steps == schema["steps"]["default"]
                             and s.seed == schema["seed"]["default"])
s.room_type, s.model, s.seed, s.candidates, s.steps = "bedroom", model, 3, 2, 10


def rooms():
    return [c for c in bpy.data.collections if "hierrel_scene" in c]


def furniture(col):
    return [o for o in col.objects if o.get("hierrel_index") is not None]


def engine_pid():
    e = backend.current_engine()
    return e.pid if e is not None else None


def select(objs):
    for o in bpy.context.scene.objects:
        o.select_set(False)
    for o in objs:
        o.select_set(True)
    bpy.context.view_layer.objects.active = objs[0] if objs else None


def floor_box(col):
    """The world x/y bounding box of the room's floor mesh (as Blender shows it)."""
    fl = next(o for o in col.objects if o.name.split(".")[0] == "floor")
    pts = [fl.matrix_world @ v.co for v in fl.data.vertices]
    return (min(p.x for p in pts), min(p.y for p in pts), max(p.x for p in pts), max(p.y for p in pts))


def gap(a, b):
    """The distance between two boxes along the axis that separates them most."""
    return max(b[0] - a[2], a[0] - b[2], b[1] - a[3], a[1] - b[3])


def least_gap():
    """The smallest distance between the floor boxes of two rooms (inf for < 2 rooms)."""
    boxes = [floor_box(c) for c in rooms()]
    gaps = [gap(a, b) for i, a in enumerate(boxes) for b in boxes[i + 1:]]
    return min(gaps) if gaps else float("inf")


def gap_of_new(before):
    """The smallest distance from a room made since `before` to any other room."""
    new = [c for c in rooms() if c.name not in before]
    assert new, "no new room"
    return min(gap(floor_box(c), floor_box(o)) for c in new for o in rooms() if o != c)


def call(op):
    """An operator's result, or the text of the error it reported."""
    try:
        return list(op())
    except RuntimeError as e:  # bpy raises an operator's ERROR report as RuntimeError
        return str(e)


pids = []
before_objects = set(bpy.data.objects)
report["generate"] = call(bpy.ops.hierrel.generate)
pids.append(engine_pid())
cols = rooms()
report["rooms"] = len(cols)
col = cols[0]
doc = json.loads(col["hierrel_scene"])
report["objects_match"] = len(furniture(col)) == len(doc["objects"])
report["props"] = all(o.get("class") == doc["objects"][o["hierrel_index"]]["class"] and "model_id" in o for o in furniture(col))
report["materials"] = all(len(o.data.materials) > 0 for o in furniture(col))
report["floor_walls"] = sorted(o.name.split(".")[0] for o in col.objects if o.name.split(".")[0] in ("floor", "walls"))
report["recipe"] = json.loads(col["hierrel_request"])
# Undo: the operators register with UNDO, and every object Generate made lives in the
# room collections it made (Next Seed's undo step is replayed below).
report["undo_flags"] = all("UNDO" in getattr(bpy.types, n).bl_options for n in (
    "HIERREL_OT_generate", "HIERREL_OT_rearrange", "HIERREL_OT_complete", "HIERREL_OT_next_seed"))
made = set(bpy.data.objects) - before_objects
report["confined"] = all(any(c in cols for c in o.users_collection) for o in made) and len(made) > 0

# Generate on an L-shaped floor mesh (the footprint is the floor plan).
verts = [(0, 0, 0), (4, 0, 0), (4, 2, 0), (2, 2, 0), (2, 4, 0), (0, 4, 0)]
mesh = bpy.data.meshes.new("L")
mesh.from_pydata(verts, [], [[0, 1, 2, 3], [0, 3, 4, 5]])
floor = bpy.data.objects.new("L-floor", mesh)
bpy.context.scene.collection.objects.link(floor)
floor.location = (10, 10, 0)
select([floor])
s.model, s.candidates = floor_model, 1
before = set(rooms())
report["generate_floor"] = call(bpy.ops.hierrel.generate)
pids.append(engine_pid())
lcol = next(c for c in rooms() if c not in before)
poly = json.loads(lcol["hierrel_scene"])["floor"]["polygons"][0]
report["l_floor"] = sorted((round(x, 3), round(z, 3)) for x, z in poly)
report["l_offset"] = list(lcol["hierrel_offset"])

# Three candidates with nothing selected: beside the rooms there, never on top.
select([])
s.model, s.candidates = model, 3
report["generate_3"] = call(bpy.ops.hierrel.generate)
pids.append(engine_pid())
report["rooms_after_3"] = len(rooms())
report["least_gap"] = least_gap()

# Rearrange two objects of the first room with the sidebar on another room type and
# no model: the room's own model is used.
s.room_type, s.model = "diningroom", ""
col = cols[0]
objs = sorted(furniture(col), key=lambda o: o["hierrel_index"])[:2]
select(objs)
classes = [o["class"] for o in objs]
old = json.loads(col["hierrel_scene"])["objects"]
report["rearrange"] = call(bpy.ops.hierrel.rearrange)
pids.append(engine_pid())
new = json.loads(col["hierrel_scene"])["objects"]
report["rearrange_classes_kept"] = [new[i]["class"] for i in range(2)] == classes and len(new) == len(old)
report["rearrange_sizes_kept"] = all(new[i]["size"] == old[i]["size"] for i in range(2))
report["rearrange_moved"] = any(new[i]["position"] != old[i]["position"] for i in range(2))
report["rearrange_count"] = len(furniture(col)) == len(new)
report["rearrange_recipe_model"] = json.loads(col["hierrel_request"])["request"].get("model")

# Complete from two kept objects.
objs = sorted(furniture(col), key=lambda o: o["hierrel_index"])[:2]
select(objs)
kept = [json.loads(col["hierrel_scene"])["objects"][o["hierrel_index"]] for o in objs]
report["complete"] = call(bpy.ops.hierrel.complete)
pids.append(engine_pid())
done = json.loads(col["hierrel_scene"])["objects"]
report["complete_kept"] = done[:2] == kept
report["complete_count"] = len(furniture(col)) == len(done)
report["one_engine"] = len(set(pids)) == 1 and pids[0] is not None

# Next Seed on the second unconditional room: replaced in place, one undo step.
s.room_type, s.model = "bedroom", model
col = cols[1]
rec = json.loads(col["hierrel_request"])
root = build.room_root(col)
where = tuple(round(v, 4) for v in root.matrix_world.translation)
for o in col.objects:
    o["old_marker"] = 1
n_rooms = len(rooms())
select([furniture(col)[0]])
bpy.ops.ed.undo_push(message="before Next Seed")
report["next_seed"] = call(bpy.ops.hierrel.next_seed)
# Blender pushes an operator's undo step when it returns FINISHED in a window; the
# headless module does not, so that push is made here.
bpy.ops.ed.undo_push(message="Next Seed")
after = json.loads(col["hierrel_request"])
report["next_seed_seed"] = [rec["request"]["seed"], after["request"]["seed"]]
report["next_seed_same_model"] = after["request"].get("model") == rec["request"].get("model")
report["next_seed_replaced"] = not any(o.get("old_marker") for o in col.objects) and len(furniture(col)) > 0
report["next_seed_location"] = tuple(round(v, 4) for v in build.room_root(col).matrix_world.translation) == where
report["next_seed_rooms"] = len(rooms()) == n_rooms
bpy.ops.ed.undo()
back = [c for c in rooms() if json.loads(c["hierrel_request"]) == rec]
report["undo_restores"] = (len(back) == 1 and all(o.get("old_marker") for o in back[0].objects)
                           and len(rooms()) == n_rooms)
bpy.ops.ed.redo()
report["redo_next_seed"] = any(json.loads(c["hierrel_request"]) == after for c in rooms())
s = bpy.context.scene.hierrel  # references do not survive undo

# A floor mesh of 0.2 m is refused by the engine, which names its size.
mesh = bpy.data.meshes.new("tiny")
mesh.from_pydata([(0, 0, 0), (0.2, 0, 0), (0.2, 0.2, 0), (0, 0.2, 0)], [], [[0, 1, 2, 3]])
tiny = bpy.data.objects.new("tiny-floor", mesh)
bpy.context.scene.collection.objects.link(tiny)
select([tiny])
s.model, s.candidates = floor_model, 1
n_rooms = len(rooms())
report["tiny_floor"] = call(bpy.ops.hierrel.generate)
report["tiny_floor_no_room"] = len(rooms()) == n_rooms
select([])
s.model = model

# The modal path (a button press) on fake context/event objects against the real
# engine: a timer tick keeps it running, Esc kills the engine, the next press works.
fake_wm = types.SimpleNamespace(event_timer_remove=lambda t: None, progress_end=lambda: None,
                                progress_update=lambda v: None)
fake_ctx = types.SimpleNamespace(window_manager=fake_wm,
                                 workspace=types.SimpleNamespace(status_text_set=lambda t: None))
eng = backend.get_engine("")
job = backend.Job(eng, {"model": model, "count": 256, "sampler": "ddpm"})
reports = []
op = types.SimpleNamespace(_job=job, _timer=None, report=lambda kind, msg: reports.append(msg))
op._end = lambda ctx: operators._JobOperator._end(op, ctx)
op._failed = lambda j: operators._JobOperator._failed(op, j)
op._finish = lambda ctx, j: operators._JobOperator._finish(op, ctx, j)
report["modal_first"] = job.poll()
proc = eng._proc.proc
report["modal_tick"] = sorted(operators._JobOperator.modal(op, fake_ctx, types.SimpleNamespace(type="TIMER")))
report["modal_esc"] = sorted(operators._JobOperator.modal(op, fake_ctx, types.SimpleNamespace(type="ESC")))
report["engine_killed"] = proc.poll() is not None and eng.pid is None
report["modal_other"] = sorted(operators._JobOperator.modal(
    types.SimpleNamespace(_job=None), fake_ctx, types.SimpleNamespace(type="MOUSEMOVE")))
names = {c.name for c in rooms()}
report["after_esc"] = call(bpy.ops.hierrel.generate)
report["after_esc_gap"] = gap_of_new(names)
pid = engine_pid()
report["after_esc_new_engine"] = pid is not None and pid != proc.pid
os.kill(pid, signal.SIGKILL)
time.sleep(0.2)
names = {c.name for c in rooms()}
report["after_kill9"] = call(bpy.ops.hierrel.generate)
report["after_kill9_gap"] = gap_of_new(names)
report["after_kill9_new_engine"] = engine_pid() not in (None, pid)

# The "Keep physical" checkbox and its weight reach the request; the weight only
# once the user set it.
settings = bpy.context.scene.hierrel
report["physical_default"] = settings.physical
on = operators.sidebar_request(settings, 1, 0)
settings.physical = False
off = operators.sidebar_request(settings, 1, 0)
settings.physical = True
settings.guidance_weight = 2.0
weighted = operators.sidebar_request(settings, 1, 0)
report["guidance_on"] = on["guidance"]
report["guidance_off"] = off["guidance"]
report["guidance_weighted"] = weighted["guidance"]

prefs = bpy.context.preferences.addons[ADDON].preferences
# The Check button: the engine found, its path and version.
prefs.engine_path = ""
report["check"] = call(bpy.ops.hierrel.check_engine)
report["check_status"] = dict(operators.ENGINE_STATUS)

# An engine that answers with no rooms: an error, never "0 room(s) generated".
fake = workdir / "fake-hierrel"
fake.write_text(f"""#!{sys.executable}
import json, sys
for line in sys.stdin:
    m = json.loads(line)
    if m["op"] == "shutdown":
        print(json.dumps({{"type": "result", "id": m.get("id")}}), flush=True)
        break
    if m["op"] == "version":
        out = {{"version": "fake", "protocol": 1}}
    else:
        out = {{"rooms": [], "settle": None, "seconds": 0.0}}
    print(json.dumps({{"type": "result", "id": m.get("id"), **out}}), flush=True)
""")
fake.chmod(0o755)
prefs.engine_path = str(fake)
n_rooms = len(rooms())
report["empty"] = call(bpy.ops.hierrel.generate)
report["empty_no_room"] = len(rooms()) == n_rooms
report["check_fake"] = call(bpy.ops.hierrel.check_engine)
report["check_fake_version"] = operators.ENGINE_STATUS.get("version")

# A missing engine is reported, never a crash: a wrong path, then nothing anywhere.
prefs.engine_path = "/nonexistent/hierrel"
report["missing_engine"] = call(bpy.ops.hierrel.generate)
report["check_missing"] = call(bpy.ops.hierrel.check_engine)
prefs.engine_path = ""
saved = {k: os.environ.get(k) for k in ("HIERREL_BIN", "PATH")}
os.environ.pop("HIERREL_BIN", None)
os.environ["PATH"] = str(workdir / "empty-path")
report["nothing_found"] = call(bpy.ops.hierrel.generate)
for k, v in saved.items():
    if v is not None:
        os.environ[k] = v

# Unregister stops the engine (shutdown: exit status 0).
report["restart"] = call(bpy.ops.hierrel.check_engine)
proc = backend.current_engine()._proc.proc
bpy.ops.preferences.addon_disable(module=ADDON)
report["unregister_stops"] = proc.poll()

# No temporary folder is left behind (success, failure and cancel alike).
report["temp_left"] = sorted(p.name for p in Path(tempfile.gettempdir()).glob("hierrel-*"))
print("REPORT" + json.dumps(report))
