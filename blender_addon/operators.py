"""The HierRel operators: Generate room, Rearrange, Complete.

`invoke` (a button press) runs the worker as a modal operator with a timer: the UI
stays responsive, the status bar shows the stage and Esc cancels. `execute`
(scripts, tests, render farms) runs the same job to its end. Either way the result
is one undo step."""

from __future__ import annotations

import json
from pathlib import Path

import bpy

from . import backend, build

JOB_TIMEOUT = 600.0


def prefs(context):
    addon = context.preferences.addons.get(__package__)
    return addon.preferences if addon else None


def _common_args(settings, model: str, count: int, seed: int) -> list:
    args = ["--count", count, "--seed", seed, "--sampler", settings.sampler, "--steps", settings.steps]
    args += ["--eta", 1.0 if settings.sampler == "ddim" else 0.0]
    if settings.physical:
        w = settings.guidance_weight
        args += ["--guidance", "all", "--collision-weight", w, "--floor-weight", w, "--door-weight", w]
    else:
        args += ["--guidance", "none"]
    return args + (["--model", model] if model else ["--room", settings.room_type])


def _model(settings, floor: bool) -> str:
    if settings.model.strip():
        return settings.model.strip()
    return f"{settings.room_type}-{'floor' if floor else 'uncond'}"


def _mesh_floor(obj) -> tuple[list, tuple[float, float]]:
    """The selected mesh's footprint: world-space outline, centred; and the centre."""
    mw = obj.matrix_world
    verts = [(mw @ v.co) for v in obj.data.vertices]
    flat = [(v.x, v.y) for v in verts]
    poly = backend.outline(flat, [list(p.vertices) for p in obj.data.polygons])
    xs, ys = [p[0] for p in poly], [p[1] for p in poly]
    cx, cy = (min(xs) + max(xs)) / 2, (min(ys) + max(ys)) / 2
    # Blender (x, y) → scene (x, z = −y), centred on the origin.
    return [(x - cx, -(y - cy)) for x, y in poly], (cx, cy)


class _JobOperator:
    """Shared modal/exec machinery; subclasses build the job and apply its result."""

    _timer = None
    _job = None

    def make_job(self, context):
        raise NotImplementedError

    def apply(self, context, job) -> None:
        raise NotImplementedError

    def _prepare(self, context):
        p = prefs(context)
        try:
            binary = backend.find_binary(p.worker_path if p else "")
            return self.make_job(context, binary, p.library_path if p else "")
        except backend.BackendError as e:
            self.report({"ERROR"}, str(e))
            return None

    def _finish(self, context, job):
        try:
            self.apply(context, job)
        except (backend.BackendError, OSError, RuntimeError, KeyError, ValueError) as e:
            self.report({"ERROR"}, f"HierRel: {e}")
            return {"CANCELLED"}
        finally:
            job.cleanup()
        return {"FINISHED"}

    def execute(self, context):
        job = self._prepare(context)
        if job is None:
            return {"CANCELLED"}
        try:
            job.wait(JOB_TIMEOUT)
        except backend.BackendError as e:
            self.report({"ERROR"}, f"HierRel worker: {e}")
            job.cleanup()
            return {"CANCELLED"}
        return self._finish(context, job)

    def invoke(self, context, event):
        self._job = self._prepare(context)
        if self._job is None:
            return {"CANCELLED"}
        wm = context.window_manager
        self._timer = wm.event_timer_add(0.1, window=context.window)
        wm.modal_handler_add(self)
        wm.progress_begin(0, 2)
        context.workspace.status_text_set("HierRel: generating… (Esc cancels)")
        return {"RUNNING_MODAL"}

    def _end(self, context):
        wm = context.window_manager
        wm.event_timer_remove(self._timer)
        wm.progress_end()
        context.workspace.status_text_set(None)

    def modal(self, context, event):
        if event.type == "ESC":
            self._job.cancel()
            self._job.cleanup()
            self._end(context)
            self.report({"WARNING"}, "HierRel: cancelled")
            return {"CANCELLED"}
        if event.type != "TIMER":
            return {"PASS_THROUGH"}
        state = self._job.poll()
        if state == "running":
            context.window_manager.progress_update(0 if self._job.stage == "generate" else 1)
            context.workspace.status_text_set(f"HierRel: {self._job.stage}… (Esc cancels)")
            return {"RUNNING_MODAL"}
        self._end(context)
        if state == "failed":
            self.report({"ERROR"}, f"HierRel worker: {self._job.error}")
            self._job.cleanup()
            return {"CANCELLED"}
        return self._finish(context, self._job)


class HIERREL_OT_generate(_JobOperator, bpy.types.Operator):
    """Generate furnished rooms; with a mesh selected, its footprint is the floor plan"""

    bl_idname = "hierrel.generate"
    bl_label = "Generate Room"
    bl_options = {"REGISTER", "UNDO"}

    def make_job(self, context, binary, library):
        s = context.scene.hierrel
        obj = context.active_object
        floor = obj is not None and obj.type == "MESH" and obj.select_get() and build.room_of(obj) is None
        job = backend.Job(binary=binary, generate_args=[], library=library)
        self._centre, self._floor = (0.0, 0.0), floor
        args = _common_args(s, _model(s, floor), s.candidates, s.seed)
        if floor:
            poly, self._centre = _mesh_floor(obj)
            args += ["--floor", job.write_input("floor", backend.floor_scene(s.room_type, poly))]
        job.generate_args = args
        return job

    def apply(self, context, job):
        x = self._centre[0]
        made = []
        for doc, glb in job.rooms():
            doc["floor_conditioned"] = self._floor
            xs = [p[0] for p in doc["floor"]["polygons"][0]]
            width = max(xs) - min(xs)
            made.append(build.room_collection(doc, glb, (x, self._centre[1])))
            x += width + 1.0
        self.report({"INFO"}, f"HierRel: {len(made)} room(s) generated{_settle_note(job)}")


def _settle_note(job) -> str:
    """How far the settle step moved the furniture, for the status report."""
    r = job.settle_report()
    if not r:
        return ""
    note = f"; settle moved furniture {r['mean_moved_m'] * 100:.0f} cm on average (at most {r['max_moved_m'] * 100:.0f} cm)"
    if r["unresolved_rooms"]:
        note += f", {r['unresolved_rooms']} room(s) still with a conflict"
    return note


def _selected_room(context):
    objs = [o for o in context.selected_objects if build.object_index(o) is not None]
    if not objs:
        raise backend.BackendError("select furniture objects of a HierRel room")
    rooms = {build.room_of(o) for o in objs}
    if len(rooms) != 1 or None in rooms:
        raise backend.BackendError("select furniture of one HierRel room")
    col = rooms.pop()
    return col, json.loads(col[build.ROOM_PROP]), sorted(objs, key=build.object_index)


class _EditOperator(_JobOperator):
    keep_all: bool = False

    def make_job(self, context, binary, library):
        s = context.scene.hierrel
        col, doc, objs = _selected_room(context)
        self._col, self._objs = col, objs
        given = [doc["objects"][build.object_index(o)] for o in objs]
        job = backend.Job(binary=binary, generate_args=[], library=library)
        sub = backend.scene_doc(dict(doc, objects=given))
        flag = "--keep" if self.keep_all else "--objects"
        model = _model(s, floor=doc.get("floor_conditioned", False))
        args = _common_args(s, model, 1, s.seed) + [flag, job.write_input("given", sub)]
        if doc.get("floor_conditioned"):
            args += ["--floor", job.write_input("floor", sub)]
        job.generate_args = args
        return job


class HIERREL_OT_rearrange(_EditOperator, bpy.types.Operator):
    """Re-place the selected furniture (classes, sizes and shapes kept)"""

    bl_idname = "hierrel.rearrange"
    bl_label = "Rearrange"
    bl_options = {"REGISTER", "UNDO"}

    def apply(self, context, job):
        ((doc, _glb),) = job.rooms()
        room = json.loads(self._col[build.ROOM_PROP])
        idx = [build.object_index(o) for o in self._objs]
        # The room keeps its other objects; the selected ones take the new placements.
        for i, o in zip(idx, doc["objects"]):
            room["objects"][i] = o
        glb = _reexport(job, room)
        kept = build.replace_objects(self._col, room, glb, {i: i for i in idx}, self._objs)
        self.report({"INFO"}, f"HierRel: {len(kept)} object(s) rearranged")


class HIERREL_OT_complete(_EditOperator, bpy.types.Operator):
    """Keep the selected furniture and add the rest of the room"""

    bl_idname = "hierrel.complete"
    bl_label = "Complete"
    bl_options = {"REGISTER", "UNDO"}
    keep_all = True

    def apply(self, context, job):
        ((doc, glb),) = job.rooms()
        room = json.loads(self._col[build.ROOM_PROP])
        n = len(self._objs)
        # The completed room: the kept objects (now indices 0..n) and the added ones;
        # the unselected furniture it had is replaced.
        others = [o for o in self._col.objects if build.object_index(o) is not None and o not in self._objs]
        for k, o in enumerate(self._objs):
            o[build.INDEX_PROP] = k
        added = range(n, len(doc["objects"]))
        room = dict(room, objects=doc["objects"])
        build.replace_objects(self._col, room, glb, {i: i for i in added}, others)
        self.report({"INFO"}, f"HierRel: {len(added)} object(s) added")


def _reexport(job, doc) -> Path:
    """Exports `doc` to .glb with the job's worker; returns the path."""
    import subprocess

    p = job.write_input("edited", backend.scene_doc(doc))
    out = job.workdir / "edited.glb"
    args = [str(job.binary), "export", str(p), "--out", str(out)]
    if job.library:
        args += ["--library", backend.bpy_abspath(job.library)]
    r = subprocess.run(args, capture_output=True, text=True)
    if r.returncode != 0:
        raise backend.BackendError(r.stderr.strip().removeprefix("error: "))
    return out


CLASSES = (HIERREL_OT_generate, HIERREL_OT_rearrange, HIERREL_OT_complete)
