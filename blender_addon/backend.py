"""The worker side of the add-on, free of bpy so it can be tested anywhere:
finding the ``hierrel`` executable, writing the scene files a job needs, running
``hierrel generate`` + ``hierrel export`` as a cancellable background process, and
the floor-plan outline of a mesh.

Blender's coordinates are Z-up; hierrel scenes (and glTF) are Y-up:
scene (x, y, z) = Blender (x, z, −y).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

from .names import file_stem

# The settle step's report beside the generated rooms (hierrel_scene::io::SETTLE_REPORT_FILE).
SETTLE_REPORT = "settle.json"


class BackendError(RuntimeError):
    """A problem reported to the Blender user."""


def find_binary(preference: str = "") -> Path:
    """The worker: the add-on preference, ``$HIERREL_BIN``, ``target/release/hierrel``
    of the source tree holding this add-on, or ``hierrel`` on ``PATH``."""
    for cand in (preference, os.environ.get("HIERREL_BIN", "")):
        if cand:
            p = Path(bpy_abspath(cand))
            if p.is_file() and os.access(p, os.X_OK):
                return p
            raise BackendError(f"hierrel worker not found or not executable: {p}")
    here = Path(__file__).resolve()
    for parent in here.parents:
        p = parent / "target" / "release" / "hierrel"
        if p.is_file():
            return p
    found = shutil.which("hierrel")
    if found:
        return Path(found)
    raise BackendError(
        "hierrel worker not found: set its path in the add-on preferences (Edit > Preferences > Add-ons > HierRel)"
        " or build it with `make build`"
    )


def bpy_abspath(p: str) -> str:
    """Blender's `//relative` paths, resolved when bpy is present."""
    try:
        import bpy

        return bpy.path.abspath(p)
    except ImportError:
        return p


def to_scene(x: float, y: float, z: float) -> tuple[float, float, float]:
    """Blender (Z-up) → scene (Y-up)."""
    return (x, z, -y)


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
    out = []
    n = len(poly)
    for i, p in enumerate(poly):
        a, c = poly[i - 1], poly[(i + 1) % n]
        cross = (p[0] - a[0]) * (c[1] - p[1]) - (p[1] - a[1]) * (c[0] - p[0])
        if abs(cross) > 1e-9:
            out.append(p)
    if len(out) < 3:
        raise BackendError("the selected mesh's outline has fewer than 3 corners")
    return out


def floor_scene(room: str, polygon: list[tuple[float, float]], objects: Optional[list] = None, sid: str = "blender") -> dict:
    """A scene document holding a floor polygon (scene x/z metres) and objects."""
    return {
        "format": "hierrel.scene",
        "version": 1,
        "id": sid,
        "room_type": room,
        "floor": {"polygons": [[[float(x), float(z)] for x, z in polygon]]},
        "objects": objects or [],
    }


def scene_doc(doc: dict) -> dict:
    """A room document as a `hierrel.scene` file (the add-on's own keys removed)."""
    out = {k: v for k, v in doc.items() if k != "floor_conditioned"}
    out.update(format="hierrel.scene", version=1)
    return out


@dataclass
class Job:
    """One worker run: ``hierrel generate`` (and ``hierrel export`` of its rooms) in a
    temporary folder, polled from a timer and cancellable."""

    binary: Path
    generate_args: list
    library: str = ""
    workdir: Path = field(default_factory=lambda: Path(tempfile.mkdtemp(prefix="hierrel-blender-")))
    proc: Optional[subprocess.Popen] = None
    stage: str = "generate"
    error: str = ""

    @property
    def out(self) -> Path:
        return self.workdir / "rooms"

    @property
    def glb(self) -> Path:
        return self.workdir / "glb"

    def write_input(self, name: str, doc: dict) -> Path:
        p = self.workdir / f"{name}.json"
        p.write_text(json.dumps(doc))
        return p

    def _spawn(self, args: list) -> None:
        self.proc = subprocess.Popen(
            [str(self.binary), *map(str, args)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
        )

    def start(self) -> None:
        self._spawn(["generate", *self.generate_args, "--no-render", "--out", self.out])

    def poll(self) -> str:
        """Advances the job; returns 'running', 'done' or 'failed' (see ``error``)."""
        if self.proc is None:
            self.start()
            return "running"
        rc = self.proc.poll()
        if rc is None:
            return "running"
        _, err = self.proc.communicate()
        if rc != 0:
            self.error = (err or "").strip().removeprefix("error: ") or f"hierrel {self.stage} exited with {rc}"
            return "failed"
        if self.stage == "generate":
            self.stage = "export"
            args = ["export", self.out, "--all", "--out", self.glb]
            if self.library:
                args += ["--library", bpy_abspath(self.library)]
            self._spawn(args)
            return "running"
        return "done"

    def wait(self, timeout: float = 600.0) -> None:
        """Runs the job to its end (scripts and tests); raises BackendError on failure."""
        import time

        t0 = time.time()
        while True:
            st = self.poll()
            if st == "done":
                return
            if st == "failed":
                raise BackendError(self.error)
            if time.time() - t0 > timeout:
                self.cancel()
                raise BackendError(f"the hierrel worker did not finish within {timeout:.0f} s")
            time.sleep(0.02)

    def cancel(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.proc.kill()

    def rooms(self) -> list[tuple[dict, Path]]:
        """The generated scenes with their .glb files, in order."""
        out = []
        for f in sorted(self.out.glob("*.json")):
            if f.name == SETTLE_REPORT:
                continue
            doc = json.loads(f.read_text())
            out.append((doc, self.glb / f"{file_stem(doc['id'])}.glb"))
        return out

    def settle_report(self) -> Optional[dict]:
        """The settle step's report (settle.json), when the step ran."""
        f = self.out / SETTLE_REPORT
        return json.loads(f.read_text()) if f.is_file() else None

    def cleanup(self) -> None:
        shutil.rmtree(self.workdir, ignore_errors=True)
