"""The HierRel operators: Generate Room, Rearrange, Complete, Next Seed, and Check
(the engine, from the preferences).

Every press goes to the session's one engine (``hierrel serve``, started on the
first press and kept: ``backend.get_engine``) as a generate message and then an
export of the rooms to .glb. `invoke` (a button press) runs it as a modal operator
with a timer: the UI stays responsive, the status bar shows the progress and Esc
cancels (the engine is killed; the next press starts a new one). `execute`
(scripts, tests, render farms) runs the same job to its end. Either way the result
is one undo step.

Rearrange, Complete and Next Seed take the model and room type from the selected
room's stored request (build.RECIPE_PROP), never from the sidebar; the sidebar gives
the sampler, seed and guidance of a Rearrange or Complete."""

from __future__ import annotations

import json
from typing import TYPE_CHECKING, Optional

import bpy

from . import backend, build

#: The last *Check* of the engine (preferences): see backend.engine_status.
ENGINE_STATUS: dict = {}


def prefs(context):
    addon = context.preferences.addons.get(__package__)
    return addon.preferences if addon else None


def _pref(context, name: str) -> str:
    p = prefs(context)
    return getattr(p, name) if p else ""


def sidebar_request(settings, count: int, seed: int) -> dict:
    """The sampling part of a request from the sidebar: count, seed, sampler (with
    its steps for DDIM) and guidance; the weight only when the user set it (else the
    model card's)."""
    req: dict = {"count": int(count), "seed": int(seed), "sampler": settings.sampler}
    if settings.sampler == "ddim":
        req["steps"] = int(settings.steps)
    g: dict = {"mode": "all" if settings.physical else "none"}
    if settings.physical and settings.is_property_set("guidance_weight"):
        w = float(settings.guidance_weight)
        g.update(collision_weight=w, floor_weight=w, door_weight=w)
    req["guidance"] = g
    return req


def sidebar_model(settings) -> dict:
    """The sidebar's model (a folder or a shipped name) or, without one, its room type
    (the engine then picks `<room>-uncond`, or `<room>-floor` with a floor)."""
    m = backend.model_spec(settings.model)
    return {"model": m} if m else {"room": settings.room_type}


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
    _job: Optional[backend.Job] = None

    if TYPE_CHECKING:
        # bpy.types.Operator's, which every subclass inherits after this class.
        def report(self, type: set[str], message: str) -> None: ...

    def make_job(self, context, library: str) -> backend.Job:
        """The press's job (its engine is set by _prepare, once the request is made)."""
        raise NotImplementedError

    def apply(self, context, job: backend.Job) -> None:
        raise NotImplementedError

    def _prepare(self, context) -> Optional[backend.Job]:
        try:
            job = self.make_job(context, _pref(context, "library_path"))
            job.engine = backend.get_engine(_pref(context, "engine_path"))
            return job
        except backend.BackendError as e:
            self.report({"ERROR"}, f"HierRel: {e}")
            return None

    def _finish(self, context, job: backend.Job):
        try:
            self.apply(context, job)
        except (backend.BackendError, OSError, RuntimeError, KeyError, ValueError, IndexError) as e:
            self.report({"ERROR"}, f"HierRel: {e}")
            return {"CANCELLED"}
        finally:
            job.cleanup()
        return {"FINISHED"}

    def _failed(self, job: backend.Job):
        job.cleanup()
        self.report({"ERROR"}, f"HierRel engine: {job.error}")
        return {"CANCELLED"}

    def execute(self, context):
        job = self._prepare(context)
        if job is None:
            return {"CANCELLED"}
        try:
            job.wait()
        except backend.BackendError:
            return self._failed(job)
        return self._finish(context, job)

    def invoke(self, context, event):
        self._job = self._prepare(context)
        if self._job is None:
            return {"CANCELLED"}
        if self._job.poll() == "failed":
            return self._failed(self._job)
        wm = context.window_manager
        self._timer = wm.event_timer_add(0.1, window=context.window)
        wm.modal_handler_add(self)
        wm.progress_begin(0, 100)
        context.workspace.status_text_set("HierRel: generating… (Esc cancels)")
        return {"RUNNING_MODAL"}

    def _end(self, context):
        wm = context.window_manager
        if self._timer is not None:
            wm.event_timer_remove(self._timer)
            self._timer = None
        wm.progress_end()
        context.workspace.status_text_set(None)

    def cancel(self, context):
        """Blender ends the modal operator (a file is loaded, the window closes)."""
        if self._job is not None:
            self._job.cancel()
        self._end(context)

    def modal(self, context, event):
        if event.type == "ESC":
            self._job.cancel()
            self._end(context)
            self.report({"WARNING"}, "HierRel: cancelled")
            return {"CANCELLED"}
        if event.type != "TIMER":
            return {"PASS_THROUGH"}
        state = self._job.poll()
        if state == "running":
            prog = self._job.progress
            if prog is not None and prog[1] > 0:
                context.window_manager.progress_update(int(90 * prog[0] / prog[1]))
                text = f"HierRel: generating {prog[0]}/{prog[1]} rooms… (Esc cancels)"
            else:
                text = f"HierRel: {'exporting' if self._job.stage == 'export' else 'generating'}… (Esc cancels)"
            context.workspace.status_text_set(text)
            return {"RUNNING_MODAL"}
        self._end(context)
        if state == "failed":
            return self._failed(self._job)
        return self._finish(context, self._job)


class HIERREL_OT_generate(_JobOperator, bpy.types.Operator):
    """Generate furnished rooms beside the others; with a mesh selected, its footprint is the floor plan"""

    bl_idname = "hierrel.generate"
    bl_label = "Generate Room"
    bl_options = {"REGISTER", "UNDO"}

    def make_job(self, context, library):
        s = context.scene.hierrel
        obj = context.active_object
        floor = obj is not None and obj.type == "MESH" and obj.select_get() and build.room_of(obj) is None
        req = {**sidebar_model(s), **sidebar_request(s, s.candidates, s.seed)}
        self._preferred = (0.0, 0.0)
        if floor:
            poly, self._preferred = _mesh_floor(obj)
            req["floors"] = [{"floor": {"polygons": [[[float(x), float(z)] for x, z in poly]]}, "doors": []}]
        return backend.Job(None, req, library)

    def apply(self, context, job):
        # Every room goes beside the rooms already there (and the candidates beside
        # each other): at least backend.ROOM_GAP between floor boxes.
        taken = [build.room_box(c) for c in build.rooms()]
        made = []
        for i, (doc, glb) in enumerate(job.results()):
            box = backend.floor_box(doc)
            at = backend.place(box, self._preferred, taken)
            made.append(build.room_collection(doc, glb, at, {"request": job.request, "index": i}))
            taken.append(backend.shifted(box, at))
        self.report({"INFO"}, f"HierRel: {len(made)} room(s) generated{_settle_note(job.settle)}")


def _settle_note(report: Optional[dict]) -> str:
    """How far the settle step moved the furniture, for the status report."""
    if not report:
        return ""
    note = f"; settle moved furniture {report['mean_moved_m'] * 100:.0f} cm on average (at most {report['max_moved_m'] * 100:.0f} cm)"
    if report.get("unresolved_rooms"):
        note += f", {report['unresolved_rooms']} room(s) still with a conflict"
    return note


def _selected_room(context):
    """The one room whose furniture is selected: its collection, document and the
    selected furniture (by index)."""
    objs = [o for o in context.selected_objects if build.object_index(o) is not None]
    if not objs:
        raise backend.BackendError("select furniture objects of a HierRel room")
    rooms = {build.room_of(o) for o in objs}
    if len(rooms) != 1 or None in rooms:
        raise backend.BackendError("select furniture of one HierRel room")
    col = rooms.pop()
    return col, json.loads(col[build.ROOM_PROP]), sorted(objs, key=build.object_index)


def _selected_collection(context):
    """The one room any selected (or the active) object belongs to."""
    objs = list(context.selected_objects)
    if context.active_object is not None and context.active_object not in objs:
        objs.append(context.active_object)
    rooms = {build.room_of(o) for o in objs} - {None}
    if len(rooms) != 1:
        raise backend.BackendError("select an object of one HierRel room")
    return rooms.pop()


def _edit_request(context, col, doc: dict, task: str, given: list) -> dict:
    """A rearrange / complete request for room `col`: its own model (or room type)
    and floor, the sidebar's sampling settings, the given objects."""
    s = context.scene.hierrel
    rec = build.recipe(col)
    req = {**backend.recipe_request(rec, doc), **sidebar_request(s, 1, s.seed), "task": task, "objects": given}
    if "floors" in rec.get("request", {}) or doc.get("floor_conditioned"):
        req["floors"] = [backend.floor_spec(doc)]
    return req


def merged(doc: dict, indices: list[int], objects: list[dict]) -> dict:
    """`doc` with the objects at `indices` replaced by `objects` (a rearrangement)."""
    room = json.loads(json.dumps(doc))
    for i, o in zip(indices, objects):
        room["objects"][i] = o
    return room


class HIERREL_OT_rearrange(_JobOperator, bpy.types.Operator):
    """Re-place the selected furniture (classes, sizes and shapes kept)"""

    bl_idname = "hierrel.rearrange"
    bl_label = "Rearrange"
    bl_options = {"REGISTER", "UNDO"}

    def make_job(self, context, library):
        col, doc, objs = _selected_room(context)
        self._col, self._objs = col, objs
        self._idx = [build.object_index(o) for o in objs]
        req = _edit_request(context, col, doc, "rearrange", [doc["objects"][i] for i in self._idx])
        # The room keeps its other objects; the selected ones take the new placements.
        return backend.Job(None, req, library, export_rooms=lambda rooms: [merged(doc, self._idx, rooms[0]["objects"])])

    def apply(self, context, job):
        ((room, glb),) = job.results()
        recipe = {"request": job.request, "index": 0, "merge": self._idx}
        kept = build.replace_objects(self._col, room, glb, {i: i for i in self._idx}, self._objs, recipe)
        self.report({"INFO"}, f"HierRel: {len(kept)} object(s) rearranged")


class HIERREL_OT_complete(_JobOperator, bpy.types.Operator):
    """Keep the selected furniture and add the rest of the room"""

    bl_idname = "hierrel.complete"
    bl_label = "Complete"
    bl_options = {"REGISTER", "UNDO"}

    def make_job(self, context, library):
        col, doc, objs = _selected_room(context)
        self._col, self._objs = col, objs
        req = _edit_request(context, col, doc, "complete", [doc["objects"][build.object_index(o)] for o in objs])
        # The completed room: the room's floor and id, the kept objects then the added ones.
        return backend.Job(None, req, library, export_rooms=lambda rooms: [dict(doc, objects=rooms[0]["objects"])])

    def apply(self, context, job):
        ((room, glb),) = job.results()
        n = len(self._objs)
        # The kept objects are now indices 0..n and the added ones follow; the
        # unselected furniture the room had is replaced.
        others = [o for o in self._col.objects if build.object_index(o) is not None and o not in self._objs]
        for k, o in enumerate(self._objs):
            o[build.INDEX_PROP] = k
        added = range(n, len(room["objects"]))
        build.replace_objects(self._col, room, glb, {i: i for i in added}, others, {"request": job.request, "index": 0})
        self.report({"INFO"}, f"HierRel: {len(added)} object(s) added")


class HIERREL_OT_next_seed(_JobOperator, bpy.types.Operator):
    """Regenerate the selected room in place with the next seed (same model, floor and given objects)"""

    bl_idname = "hierrel.next_seed"
    bl_label = "Next Seed"
    bl_options = {"REGISTER", "UNDO"}

    def make_job(self, context, library):
        col = _selected_collection(context)
        rec = build.recipe(col)
        if not rec.get("request"):
            raise backend.BackendError(f"{col.name} has no stored request (made by an older HierRel): generate it again")
        doc = json.loads(col[build.ROOM_PROP])
        req, index = backend.next_seed_request(rec)
        self._col, self._recipe = col, {"request": req, "index": index}
        merge = rec.get("merge")
        if merge is not None:
            # A rearranged room: the same objects re-placed, the others stay.
            self._recipe["merge"] = merge
            export = lambda rooms: [merged(doc, merge, rooms[index]["objects"])]  # noqa: E731
        elif req.get("task") == "complete":
            export = lambda rooms: [dict(doc, objects=rooms[index]["objects"])]  # noqa: E731
        else:
            export = lambda rooms: [rooms[index]]  # noqa: E731
        return backend.Job(None, req, library, export_rooms=export)

    def apply(self, context, job):
        ((room, glb),) = job.results()
        new = build.replace_room(self._col, room, glb, self._recipe)
        self.report({"INFO"}, f"HierRel: {self._col.name} regenerated with seed {self._recipe['request']['seed']}"
                              f" ({len(new)} objects){_settle_note(job.settle)}")


class HIERREL_OT_check_engine(bpy.types.Operator):
    """Find the hierrel engine and ask it its version"""

    bl_idname = "hierrel.check_engine"
    bl_label = "Check"
    bl_options = {"REGISTER"}

    def execute(self, context):
        pref = _pref(context, "engine_path")
        status = backend.engine_status(pref)
        ENGINE_STATUS.clear()
        ENGINE_STATUS.update(status, preference=pref)
        if "error" in status:
            self.report({"ERROR"}, f"HierRel: {status['error']}")
            return {"CANCELLED"}
        self.report({"INFO"}, f"HierRel engine {status['version']} (protocol {status['protocol']}): {status['path']}")
        return {"FINISHED"}


CLASSES = (HIERREL_OT_generate, HIERREL_OT_rearrange, HIERREL_OT_complete, HIERREL_OT_next_seed,
           HIERREL_OT_check_engine)
