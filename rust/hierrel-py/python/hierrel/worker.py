"""Generation and full evaluation through the ``hierrel`` executable.

The extension module never loads libtorch (so it imports next to ``bpy``); the model
runs in the persistent engine ``hierrel serve`` instead (one per process, started on
the first :func:`generate`, stopped at exit; :mod:`hierrel.engine`), and the image
metrics in a ``hierrel eval`` process. The executable is :func:`hierrel.find_binary`'s.
Results come back as :class:`hierrel.Scene` lists and dicts; every failure raises
:class:`hierrel.HierrelError` with the engine's message.
"""

from __future__ import annotations

import atexit
import json
import os
import subprocess
import tempfile
import threading
from pathlib import Path
from typing import Optional, Sequence

from ._hierrel import HierrelError, Scene, save_scenes
from .engine import REQUEST_TIMEOUT, Engine, EngineError, find_binary

_ENGINE: Optional[Engine] = None
_ENGINE_PID = 0  # the process that made _ENGINE (a forked child makes its own)
_ENGINE_LOCK = threading.Lock()


def binary() -> Path:
    """The ``hierrel`` executable (:func:`hierrel.find_binary` without a preference);
    raises :class:`HierrelError` when it is not found."""
    try:
        return find_binary()
    except EngineError as e:
        raise HierrelError(str(e)) from None


def default_engine() -> Engine:
    """The process's engine (``hierrel serve``), which :func:`generate` uses; it
    starts on the first request and is closed at exit."""
    global _ENGINE, _ENGINE_PID
    with _ENGINE_LOCK:
        if _ENGINE is None or _ENGINE_PID != os.getpid():
            if _ENGINE is None:
                atexit.register(_close_engine)
            # A forked child never talks to its parent's engine: it starts its own.
            _ENGINE, _ENGINE_PID = Engine(), os.getpid()
        return _ENGINE


def _close_engine() -> None:
    global _ENGINE
    with _ENGINE_LOCK:
        e, _ENGINE = _ENGINE, None
    if e is not None and _ENGINE_PID == os.getpid():
        e.close()


def _run(args: Sequence[str]) -> subprocess.CompletedProcess:
    p = subprocess.run([str(binary()), *map(str, args)], capture_output=True, text=True)
    if p.returncode != 0:
        msg = p.stderr.strip().removeprefix("error: ")
        raise HierrelError(msg or f"hierrel {args[0]} failed with exit code {p.returncode}")
    return p


def generate(
    model: Optional[str] = None,
    room: Optional[str] = None,
    count: Optional[int] = None,
    seed: Optional[int] = None,
    sampler: Optional[str] = None,
    steps: Optional[int] = None,
    eta: Optional[float] = None,
    floor: Optional[Scene] = None,
    rearrange: Optional[Scene] = None,
    complete: Optional[Scene] = None,
    out: Optional[os.PathLike] = None,
    guidance: Optional[str] = None,
    guidance_weight: Optional[float] = None,
    settle: Optional[bool] = None,
    floor_clamp: Optional[bool] = None,
    wall_snap: Optional[bool] = None,
    door_clamp: Optional[bool] = None,
    axis_snap: Optional[float] = None,
    overwrite: bool = False,
) -> list[Scene]:
    """Generates rooms with a trained model (a folder or a shipped model's name;
    default ``<room>-uncond`` or ``<room>-floor`` with ``floor``).

    The arguments become one generation request (``docs/schema/request.schema.json``)
    sent to the process's engine (``hierrel serve``, see :func:`default_engine`); an
    argument left at ``None`` takes the engine's default (1 room, seed 0, DDIM-50 with
    η 1), so no default is repeated here. The rooms come back in the answer (no files
    are written) unless ``out`` is given.

    ``floor``: take the floor plan of this scene (floor-conditioned models);
    ``rearrange``: re-place this scene's objects; ``complete``: keep this scene's
    objects and add the rest. ``out``: write the JSON and PNG files there (and
    ``settle.json``), as ``hierrel generate`` does.

    Physical guidance and the settle step are on by default (the model card's
    settings, else ``all`` with the settle step): ``guidance`` is ``"none"`` (raw
    samples), ``"collision"``, ``"floor"`` or ``"all"``; ``guidance_weight`` sets the
    collision, floor and door weights together (relative weights of penalties in m²;
    0 switches guidance off while keeping the settle step);
    ``settle`` switches the settle step (default: on unless ``guidance="none"``);
    ``floor_clamp`` the floor-support clamp of floor-conditioned models (default on,
    raw samples included: every step keeps each footprint on the floor, out of
    an L's notch; ``False`` gives the network's positions as they are);
    ``wall_snap`` the wall snap of floor-conditioned models (default on, raw samples
    included: every step moves each wall piece whose back is within 0.5 m of a wall
    onto it, at the data's gap; ``False`` leaves the network's distances);
    ``door_clamp`` the door clamp of floor-conditioned models (default off; on, every
    step keeps each piece below 2 m out of the doors' clearances where it fits beside
    them, where by default the settle step clears them afterwards);
    ``axis_snap`` the axis snap, degrees (every model; default 2, raw samples
    included: each yaw within that of a multiple of 90° is turned square, as the
    data stands 93-99 % of its objects; ``0`` leaves the network's angles).
    An ``out`` that holds rooms of an earlier run raises :class:`HierrelError` unless
    ``overwrite`` (then they are replaced). ``count`` and ``steps``, when given, must
    be whole numbers >= 1, else ValueError; the engine checks everything else and
    raises :class:`HierrelError` naming the field (as does an engine that could not
    be found, exited, or took longer than ``hierrel.engine.REQUEST_TIMEOUT``)."""
    for name, v in (("count", count), ("steps", steps)):
        if v is not None and (isinstance(v, bool) or not isinstance(v, int) or v < 1):
            raise ValueError(f"{name}: expected a whole number >= 1, found {v!r}")
    request: dict = {}
    g = guidance_request(guidance, guidance_weight, settle, floor_clamp, wall_snap, door_clamp, axis_snap)
    if g:
        request["guidance"] = g
    if model is not None:
        # A model folder relative to this process's working directory, sent absolute
        # (the engine keeps the working directory it started in); a name stays a name.
        request["model"] = os.path.abspath(model) if os.path.isdir(model) else str(model)
    for key, value in (("room", room), ("count", count), ("seed", seed),
                       ("sampler", sampler), ("steps", steps), ("eta", eta)):
        if value is not None:
            request[key] = value
    given = [(k, s) for k, s in (("rearrange", rearrange), ("complete", complete)) if s is not None]
    if len(given) > 1:
        raise HierrelError("rearrange and complete: expected at most one of them")
    if floor is not None:
        doc = json.loads(floor.to_json())
        request["floors"] = [{"floor": doc["floor"], "doors": doc.get("doors", [])}]
    for key, scene in given:
        doc = json.loads(scene.to_json())
        request["task"] = key
        request["objects"] = doc["objects"]
        if room is not None and room != doc["room_type"]:
            raise HierrelError(f"{key}: the scene is a {doc['room_type']}, the request is for {room}")
        if model is None and room is None:
            request["room"] = doc["room_type"]
    if out is not None:
        request["out"] = os.path.abspath(out)
        if overwrite:
            request["overwrite"] = True
    try:
        result = default_engine().generate(request, timeout=REQUEST_TIMEOUT)
    except EngineError as e:
        raise HierrelError(str(e)) from None
    return [Scene.from_json(json.dumps(doc)) for doc in result["rooms"]]


GUIDANCE_MODES = ("none", "collision", "floor", "all")


def guidance_request(guidance: Optional[str], weight: Optional[float], settle: Optional[bool],
                     floor_clamp: Optional[bool] = None, wall_snap: Optional[bool] = None,
                     door_clamp: Optional[bool] = None, axis_snap: Optional[float] = None) -> dict:
    """The ``guidance`` part of a generation request (an absent key: the model card's
    setting); bad values raise :class:`HierrelError` before any process starts."""
    g: dict = {}
    if guidance is not None:
        if guidance not in GUIDANCE_MODES:
            raise HierrelError(f"guidance: expected one of {', '.join(GUIDANCE_MODES)}, found {guidance!r}")
        g["mode"] = guidance
    if weight is not None:
        w = float(weight)
        if not (w >= 0.0 and w < float("inf")):
            raise HierrelError(f"guidance_weight: expected a finite weight >= 0, found {weight!r}")
        g.update(collision_weight=w, floor_weight=w, door_weight=w)
    if settle is not None:
        g["settle"] = bool(settle)
    if floor_clamp is not None:
        g["floor_clamp"] = bool(floor_clamp)
    if wall_snap is not None:
        g["wall_snap"] = bool(wall_snap)
    if door_clamp is not None:
        g["door_clamp"] = bool(door_clamp)
    if axis_snap is not None:
        a = float(axis_snap)
        if not (0.0 <= a <= 10.0):
            raise HierrelError(f"axis_snap: expected 0 (off) to 10 degrees, found {axis_snap!r}")
        g["axis_snap_degrees"] = a
    return g


def evaluate(
    generated: Sequence[Scene] | os.PathLike,
    reference: Sequence[Scene] | os.PathLike,
    out: os.PathLike,
    floor_conditioned: bool = False,
    backbone: str = "efficientnet-lite0",
    geometric_only: bool = False,
    reference_split: str = "train",
) -> dict:
    """Every metric of the paper (``hierrel eval``); returns ``metrics.json`` as a dict
    and leaves the report (tables, KDE plots, marked contact sheet) in ``out``."""
    out = Path(out)
    with tempfile.TemporaryDirectory(prefix="hierrel-eval-") as tmp:
        def as_path(x, name):
            if isinstance(x, (str, os.PathLike)):
                return Path(x)
            p = Path(tmp) / f"{name}.json"
            save_scenes(p, list(x))
            return p

        args = ["eval", "--generated", as_path(generated, "generated"), "--reference", as_path(reference, "reference"),
                "--out", out, "--backbone", backbone, "--reference-split", reference_split]
        if floor_conditioned:
            args.append("--floor-conditioned")
        if geometric_only:
            args.append("--geometric-only")
        _run(args)
    return json.loads((out / "metrics.json").read_text())
