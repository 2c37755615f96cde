"""Generation and full evaluation through the ``hierrel`` binary in a worker process.

The extension module never loads libtorch (so it imports next to ``bpy``); the model
and the image metrics run in the ``hierrel`` executable instead, found by
:func:`binary`. Results come back as :class:`hierrel.Scene` lists and dicts; a
failing worker raises :class:`hierrel.HierrelError` with its message.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import tempfile
from pathlib import Path
from typing import Optional, Sequence

from ._hierrel import HierrelError, Scene, load_scenes, save_scenes


def binary() -> Path:
    """The ``hierrel`` executable: ``$HIERREL_BIN``, else ``target/release/hierrel``
    of the source tree this package was built from, else ``hierrel`` on ``PATH``."""
    env = os.environ.get("HIERREL_BIN")
    if env:
        return Path(env)
    here = Path(__file__).resolve()
    for parent in here.parents:
        cand = parent / "target" / "release" / "hierrel"
        if cand.is_file():
            return cand
    found = shutil.which("hierrel")
    if found:
        return Path(found)
    raise HierrelError("the hierrel binary was not found: build it (make build) or set HIERREL_BIN")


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
    overwrite: bool = False,
) -> list[Scene]:
    """Generates rooms with a trained model (a folder or a shipped model's name;
    default ``<room>-uncond`` or ``<room>-floor`` with ``floor``).

    The arguments become one generation request (``docs/schema/request.schema.json``)
    sent to ``hierrel generate --request``; an argument left at ``None`` takes the
    engine's default (1 room, seed 0, DDIM-50 with η 1), so no default is repeated here.

    ``floor``: take the floor plan of this scene (floor-conditioned models);
    ``rearrange``: re-place this scene's objects; ``complete``: keep this scene's
    objects and add the rest. ``out``: keep the JSON and PNG files there (and
    ``settle.json``).

    Physical guidance and the settle step are on by default (the model card's
    settings, else ``all`` with the settle step): ``guidance`` is ``"none"`` (raw
    samples), ``"collision"``, ``"floor"`` or ``"all"``; ``guidance_weight`` sets the
    collision, floor and door weights together (relative weights of penalties in m²;
    0 switches guidance off while keeping the settle step);
    ``settle`` switches the settle step (default: on unless ``guidance="none"``).
    An ``out`` that holds rooms of an earlier run raises :class:`HierrelError` unless
    ``overwrite`` (then they are replaced). ``count`` and ``steps``, when given, must
    be whole numbers >= 1, else ValueError; the engine checks everything else and
    raises :class:`HierrelError` naming the field."""
    for name, v in (("count", count), ("steps", steps)):
        if v is not None and (isinstance(v, bool) or not isinstance(v, int) or v < 1):
            raise ValueError(f"{name}: expected a whole number >= 1, found {v!r}")
    request: dict = {"guidance": guidance_request(guidance, guidance_weight, settle)}
    for key, value in (("model", model), ("room", room), ("count", count), ("seed", seed),
                       ("sampler", sampler), ("steps", steps), ("eta", eta)):
        if value is not None:
            request[key] = value
    given = [(k, s) for k, s in (("rearrange", rearrange), ("complete", complete)) if s is not None]
    if len(given) > 1:
        raise HierrelError("rearrange and complete: expected at most one of them")
    with tempfile.TemporaryDirectory(prefix="hierrel-gen-") as tmp:
        for key, scene in [(k, s) for k, s in [("floor", floor), *given] if s is not None]:
            p = Path(tmp) / f"{key}.json"
            scene.save(p)
            doc = json.loads(p.read_text())
            if key == "floor":
                request["floors"] = [{"floor": doc["floor"], "doors": doc.get("doors", [])}]
            else:
                request["task"] = key
                request["objects"] = doc["objects"]
                if room is not None and room != doc["room_type"]:
                    raise HierrelError(f"{key}: the scene is a {doc['room_type']}, the request is for {room}")
                if model is None and room is None:
                    request["room"] = doc["room_type"]
        dest = Path(out) if out is not None else Path(tmp) / "out"
        request["out"] = str(dest)
        request["render"] = out is not None
        request["overwrite"] = bool(overwrite)
        req = Path(tmp) / "request.json"
        req.write_text(json.dumps(request))
        _run(["generate", "--request", req])
        return load_scenes(dest)


GUIDANCE_MODES = ("none", "collision", "floor", "all")


def guidance_request(guidance: Optional[str], weight: Optional[float], settle: Optional[bool]) -> dict:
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
