"""The engine side of the add-on, free of bpy so it can be tested anywhere: the one
``hierrel serve`` engine of the Blender session (``engine.py``, the Python package's
client), the generation requests the operators send, the defaults read from the
request schema, where new rooms go, a press as a cancellable job (generate, then
export the rooms as .glb), and the floor-plan outline of a mesh.

Blender's coordinates are Z-up; hierrel scenes (and glTF) are Y-up:
scene (x, y, z) = Blender (x, z, −y).
"""

from __future__ import annotations

import importlib.util
import json
import shutil
import sys
import tempfile
import threading
from pathlib import Path
from typing import Callable, Optional, Sequence

HERE = Path(__file__).resolve().parent
# The source tree's copies of the files the zip carries beside this one
# (scripts/build_addon.py puts them there).
_TREE_ENGINE = HERE.parent / "rust" / "hierrel-py" / "python" / "hierrel" / "engine.py"
_TREE_SCHEMA = HERE.parent / "docs" / "schema" / "request.schema.json"


def _load_engine():
    """``engine.py``: beside this file in the built zip, else the Python package's in
    the source tree (the add-on run from a checkout)."""
    try:
        from . import engine

        return engine
    except ImportError:
        if not _TREE_ENGINE.is_file():
            raise ImportError(
                f"engine.py is missing beside {HERE} and at {_TREE_ENGINE}: build the add-on with "
                "scripts/build_addon.py"
            ) from None
        name = f"{__package__}.engine" if __package__ else "hierrel_addon_engine"
        spec = importlib.util.spec_from_file_location(name, _TREE_ENGINE)
        assert spec is not None and spec.loader is not None
        mod = importlib.util.module_from_spec(spec)
        sys.modules[name] = mod
        spec.loader.exec_module(mod)
        return mod


engine = _load_engine()
EngineError = engine.EngineError
REQUEST_TIMEOUT: float = engine.REQUEST_TIMEOUT
#: Seconds the engine gets to exit when Blender quits or the add-on is disabled
#: (shorter than the package's CLOSE_TIMEOUT: Blender's quit must not hang).
QUIT_CLOSE_TIMEOUT: float = 3.0

class BackendError(RuntimeError):
    """A problem reported to the Blender user."""


# The request schema: the defaults of the sidebar ---------------------------------


def _schema_path() -> Path:
    for p in (HERE / "request.schema.json", _TREE_SCHEMA):
        if p.is_file():
            return p
    raise ImportError(
        f"request.schema.json is missing beside {HERE} and at {_TREE_SCHEMA}: build the add-on with "
        "scripts/build_addon.py"
    )


SCHEMA: dict = json.loads(_schema_path().read_text(encoding="utf-8"))


def schema_field(name: str) -> dict:
    """The schema of request field `name` (``properties.<name>``)."""
    return SCHEMA["properties"][name]


def schema_default(name: str):
    """The engine's default of request field `name`, as its schema states it."""
    return schema_field(name)["default"]


def sampler_items() -> list[tuple[str, str, str]]:
    """The samplers of the schema as Blender enum items (identifier, name, description)."""
    ref = schema_field("sampler")["$ref"].rsplit("/", 1)[-1]
    return [(v["const"], v["const"].upper(), v.get("description", "")) for v in SCHEMA["$defs"][ref]["oneOf"]]


# The session's engine ---------------------------------------------------------

_ENGINE = None
_ENGINE_LOCK = threading.Lock()
#: Temporary folders of jobs still running (removed by `cleanup_all` at the latest).
_WORKDIRS: set[Path] = set()


def bpy_abspath(p: str) -> str:
    """Blender's `//relative` paths, resolved when bpy is present."""
    try:
        import bpy

        return bpy.path.abspath(p)
    except ImportError:
        return p


def find_binary(preference: str = "") -> Path:
    """The engine executable (``engine.find_binary``: the preference, ``$HIERREL_BIN``,
    an installed ``hierrel`` package's, the source tree's, ``PATH``); raises
    BackendError, naming what was tried, when there is none."""
    try:
        return engine.find_binary(bpy_abspath(preference) if preference else "", "the add-on preference")
    except EngineError as e:
        raise BackendError(
            f"{e}. Set its path in the add-on preferences (Edit > Preferences > Add-ons > HierRel)"
        ) from None


def get_engine(preference: str = ""):
    """The session's one engine for the executable `preference` finds; a different
    executable (the preference changed) closes the old engine first."""
    global _ENGINE
    binary = find_binary(preference)
    with _ENGINE_LOCK:
        if _ENGINE is not None and _ENGINE.binary != binary:
            _ENGINE.close()
            _ENGINE = None
        if _ENGINE is None:
            _ENGINE = engine.Engine(binary=binary)
        return _ENGINE


def current_engine():
    """The session's engine, if one was made (it may not be running)."""
    return _ENGINE


def stop_engine() -> None:
    """Stops the session's engine (unregister, Blender quitting) and removes the
    temporary folders of jobs still running."""
    global _ENGINE
    with _ENGINE_LOCK:
        e, _ENGINE = _ENGINE, None
    if e is not None:
        e.close(timeout=QUIT_CLOSE_TIMEOUT)
    cleanup_all()


def cleanup_all() -> None:
    for d in list(_WORKDIRS):
        shutil.rmtree(d, ignore_errors=True)
        _WORKDIRS.discard(d)


def engine_status(preference: str = "") -> dict:
    """What the preferences show after *Check*: ``found``, ``path``, ``version``,
    ``protocol`` or ``error`` (the engine is started to answer ``version``)."""
    try:
        e = get_engine(preference)
        v = e.version()
        return {"found": True, "path": str(e.binary), "version": v.get("version"), "protocol": v.get("protocol")}
    except BackendError as err:
        return {"found": False, "error": str(err)}
    except EngineError as err:
        return {"found": True, "path": str(_ENGINE.binary) if _ENGINE else "", "error": str(err)}


# Requests -----------------------------------------------------------------------


def model_spec(model: str) -> str:
    """A model as the engine is sent it: a folder (Blender `//` paths resolved, made
    absolute: the engine's working directory is not Blender's file's) or a name."""
    m = model.strip()
    if not m:
        return ""
    p = Path(bpy_abspath(m)).expanduser()
    return str(p.resolve()) if p.is_dir() else m


def floor_spec(doc: dict) -> dict:
    """A room's floor plan and doors as a request's ``floors`` entry."""
    return {"floor": doc["floor"], "doors": doc.get("doors", [])}


def recipe_request(recipe: dict, doc: dict) -> dict:
    """The model part of a request for an edit of a stored room: the room's own model
    (or room type), never the sidebar's."""
    req = recipe.get("request", {})
    if req.get("model"):
        return {"model": req["model"]}
    return {"room": req.get("room") or doc["room_type"]}


def next_seed_request(recipe: dict) -> tuple[dict, int]:
    """The request that regenerates a stored room with the next seed, and the index of
    the room in its answer: the stored request (model, floors, given objects, sampler,
    guidance) with seed + 1, enough rooms to reach the room's index."""
    req = dict(recipe["request"])
    index = int(recipe.get("index", 0))
    req["seed"] = int(req.get("seed", schema_default("seed"))) + 1
    req["count"] = index + 1
    return req, index


def scene_doc(doc: dict) -> dict:
    """A room document as a `hierrel.scene` document (the add-on's own keys removed)."""
    out = {k: v for k, v in doc.items() if k != "floor_conditioned"}
    out.update(format="hierrel.scene", version=1)
    return out


def to_scene(x: float, y: float, z: float) -> tuple[float, float, float]:
    """Blender (Z-up) → scene (Y-up)."""
    return (x, z, -y)


# Placement ------------------------------------------------------------------------

#: The least distance between the floors of two HierRel rooms, metres.
ROOM_GAP = 1.0
# A little more than the gap, so float32 object locations never come out below it.
_GAP_MARGIN = 0.01

Box = tuple[float, float, float, float]  # min x, min y, max x, max y (Blender, metres)


def floor_box(doc: dict) -> Box:
    """The room's floor bounding box in Blender x/y relative to its centre."""
    pts = [p for poly in doc["floor"]["polygons"] for p in poly]
    xs = [p[0] for p in pts]
    ys = [-p[1] for p in pts]  # Blender y = −scene z
    return (min(xs), min(ys), max(xs), max(ys))


def _too_close(a: Box, b: Box, gap: float) -> bool:
    return a[0] < b[2] + gap and b[0] < a[2] + gap and a[1] < b[3] + gap and b[1] < a[3] + gap


def place(box: Box, preferred: tuple[float, float], taken: Sequence[Box], gap: float = ROOM_GAP) -> tuple[float, float]:
    """Where a room with floor box `box` (relative to its centre) goes: at
    `preferred` when that is at least `gap` from every box in `taken` (world boxes),
    else moved along +x past the rooms in the way."""
    x, y = preferred
    for _ in range(len(taken) + 1):
        world = (x + box[0], y + box[1], x + box[2], y + box[3])
        hits = [b for b in taken if _too_close(world, b, gap)]
        if not hits:
            return (x, y)
        x = max(b[2] for b in hits) + gap + _GAP_MARGIN - box[0]
    return (x, y)


def shifted(box: Box, at: tuple[float, float]) -> Box:
    return (box[0] + at[0], box[1] + at[1], box[2] + at[0], box[3] + at[1])


# A press as a job -------------------------------------------------------------------


class Job:
    """One press: a ``generate`` message to the engine, then an ``export`` of the rooms
    `export_rooms` makes of its answer (default: the generated rooms) into a temporary
    folder, advanced by :meth:`poll` from a timer (or :meth:`wait`) and cancellable.
    The folder is removed by :meth:`cleanup` (every path calls it)."""

    def __init__(self, eng, request: dict, library: str = "",
                 export_rooms: Optional[Callable[[list[dict]], list[dict]]] = None,
                 timeout: float = REQUEST_TIMEOUT):
        self.engine = eng
        self.request = request
        self.library = library
        self.export_rooms = export_rooms or (lambda rooms: rooms)
        self.timeout = timeout
        self.stage = "generate"
        self.handle = None
        self.error = ""
        self.rooms: list[dict] = []
        self.settle: Optional[dict] = None
        self.exported: list[dict] = []
        self.files: list[Path] = []
        self.workdir: Optional[Path] = None

    @property
    def progress(self) -> Optional[tuple[int, int]]:
        """``(done, total)`` rooms of the generate stage, when the engine said."""
        return self.handle.progress if self.handle is not None and self.stage == "generate" else None

    def start(self) -> None:
        self.handle = self.engine.submit({"op": "generate", "request": self.request}, timeout=self.timeout)

    def _fail(self, message: str) -> str:
        self.error = message
        self.stage = "failed"
        self.cleanup()
        return "failed"

    def poll(self, wait: float = 0.0) -> str:
        """Advances the job; returns 'running', 'done' or 'failed' (see ``error``)."""
        if self.stage in ("done", "failed"):
            return self.stage
        try:
            if self.handle is None:
                self.start()
                return "running"
            r = self.engine.poll(self.handle, wait=wait)
            if r is None:
                return "running"
            if self.stage == "generate":
                self.rooms = list(r.get("rooms") or [])
                self.settle = r.get("settle")
                if not self.rooms:
                    return self._fail("the engine answered the request with no rooms")
                self.exported = [scene_doc(d) for d in self.export_rooms(self.rooms)]
                self.workdir = Path(tempfile.mkdtemp(prefix="hierrel-blender-"))
                _WORKDIRS.add(self.workdir)
                msg = engine.export_message(self.exported, self.workdir, bpy_abspath(self.library) if self.library else None)
                self.stage = "export"
                self.handle = self.engine.submit(msg, timeout=self.timeout)
                return "running"
            self.files = [Path(p) for p in r.get("files") or []]
            if len(self.files) != len(self.exported) or not all(p.is_file() for p in self.files):
                return self._fail(f"the engine's export wrote {len(self.files)} file(s) for {len(self.exported)} room(s)")
            self.stage = "done"
            return "done"
        except (EngineError, BackendError, OSError) as e:
            return self._fail(str(e))
        except (KeyError, TypeError, ValueError) as e:
            return self._fail(f"unexpected answer from the engine: {e!r}")

    def wait(self) -> None:
        """Runs the job to its end (scripts and tests); raises BackendError on failure."""
        while True:
            st = self.poll(wait=0.2)
            if st == "done":
                return
            if st == "failed":
                raise BackendError(self.error)

    def cancel(self) -> None:
        """Stops the job: the engine is killed (the next press starts a new one)."""
        if self.stage not in ("done", "failed"):
            self.engine.kill()
            self.stage = "failed"
            self.error = "cancelled"
        self.cleanup()

    def cleanup(self) -> None:
        if self.workdir is not None:
            shutil.rmtree(self.workdir, ignore_errors=True)
            _WORKDIRS.discard(self.workdir)
            self.workdir = None

    def results(self) -> list[tuple[dict, Path]]:
        """The exported rooms with their .glb files, in order."""
        return list(zip(self.exported, self.files))


# The floor outline of a mesh ---------------------------------------------------------


def outline(verts: list[tuple[float, float]], faces: list[list[int]]) -> list[tuple[float, float]]:
    """The outer boundary of a flat mesh (vertices on the ground plane, faces as
    vertex index lists) as one ordered polygon: the edges used by exactly one face,
    chained. Raises BackendError for meshes without a single closed outline."""
    count: dict[tuple[int, int], int] = {}
    directed: dict[int, int] = {}
    for f in faces:
        for a, b in zip(f, f[1:] + f[:1]):
            key = (min(a, b), max(a, b))
            count[key] = count.get(key, 0) + 1
    boundary = {k for k, n in count.items() if n == 1}
    if not boundary:
        raise BackendError("the selected mesh has no boundary: expected a flat floor mesh (a plane or an L)")
    for f in faces:
        for a, b in zip(f, f[1:] + f[:1]):
            if (min(a, b), max(a, b)) in boundary:
                directed[a] = b
    start = next(iter(directed))
    loop = [start]
    while True:
        nxt = directed.get(loop[-1])
        if nxt is None:
            raise BackendError("the selected mesh's outline is not closed")
        if nxt == start:
            break
        if len(loop) > len(directed):
            raise BackendError("the selected mesh has holes or several parts: expected one floor outline")
        loop.append(nxt)
    if len(loop) != len(directed):
        raise BackendError("the selected mesh has holes or several parts: expected one floor outline")
    poly = [verts[i] for i in loop]
    # Drop collinear points (subdivided planes).
    out: list[tuple[float, float]] = []
    n = len(poly)
    for i, p in enumerate(poly):
        before, after = poly[i - 1], poly[(i + 1) % n]
        cross = (p[0] - before[0]) * (after[1] - p[1]) - (p[1] - before[1]) * (after[0] - p[0])
        if abs(cross) > 1e-9:
            out.append(p)
    if len(out) < 3:
        raise BackendError("the selected mesh's outline has fewer than 3 corners")
    return out

