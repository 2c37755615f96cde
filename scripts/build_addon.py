#!/usr/bin/env python3
"""Builds the Blender extension zip: a staging copy of ``blender_addon/`` plus the
files the add-on carries from elsewhere in the tree — the engine client
``rust/hierrel-py/python/hierrel/engine.py`` and the request schema
``docs/schema/request.schema.json`` — packed by Blender's own extension tool.

    .venv/bin/python scripts/build_addon.py [--out dist/] [--blender BLENDER]

The tool is ``blender --command extension build`` with ``--blender``, else the
``blender_ext.py`` of the bpy module of this Python (what ``make setup`` installs).
``--validate`` also runs the tool's ``validate`` on the zip. Prints the zip's path.
"""

from __future__ import annotations

import argparse
import importlib.util
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
ADDON = ROOT / "blender_addon"
#: Files copied into the add-on, by their name in the zip.
EXTRA = {
    "engine.py": ROOT / "rust" / "hierrel-py" / "python" / "hierrel" / "engine.py",
    "request.schema.json": ROOT / "docs" / "schema" / "request.schema.json",
}


def extension_tool(blender: str) -> list[str]:
    """The command that runs Blender's extension tool (``... build`` / ``validate``)."""
    if blender:
        return [blender, "--factory-startup", "--command", "extension"]
    spec = importlib.util.find_spec("bpy")
    if spec is None or not spec.submodule_search_locations:
        raise SystemExit("error: no bpy module in this Python: run it with .venv/bin/python (make setup) or pass --blender")
    for loc in spec.submodule_search_locations:
        found = sorted(Path(loc).glob("*/scripts/addons_core/bl_pkg/cli/blender_ext.py"))
        if found:
            return [sys.executable, str(found[-1])]
    raise SystemExit("error: Blender's blender_ext.py was not found in the bpy module: pass --blender")


def stage(dest: Path) -> Path:
    """The add-on's files as the zip holds them, in `dest`/hierrel."""
    src = dest / "hierrel"
    shutil.copytree(ADDON, src, ignore=shutil.ignore_patterns("__pycache__", "*.pyc", ".*"))
    for name, path in EXTRA.items():
        if not path.is_file():
            raise SystemExit(f"error: {path} is missing")
        if (src / name).exists():
            raise SystemExit(f"error: blender_addon/{name} exists: the add-on must not carry its own copy")
        shutil.copy2(path, src / name)
    return src


def build(out: Path, blender: str = "", validate: bool = False) -> Path:
    """Builds the zip into `out` (created if missing); returns its path."""
    out = out.resolve()
    out.mkdir(parents=True, exist_ok=True)
    tool = extension_tool(blender)
    with tempfile.TemporaryDirectory(prefix="hierrel-addon-") as tmp:
        src = stage(Path(tmp))
        before = set(out.glob("hierrel-*.zip"))
        p = subprocess.run([*tool, "build", "--source-dir", str(src), "--output-dir", str(out)],
                           capture_output=True, text=True)
        if p.returncode != 0:
            raise SystemExit(f"error: the extension build failed ({p.returncode}):\n{p.stdout}{p.stderr}")
    made = sorted(set(out.glob("hierrel-*.zip")) - before) or sorted(out.glob("hierrel-*.zip"))
    if not made:
        raise SystemExit(f"error: the extension tool wrote no hierrel-*.zip into {out}:\n{p.stdout}{p.stderr}")
    zip_path = max(made, key=lambda z: z.stat().st_mtime)
    if validate:
        v = subprocess.run([*tool, "validate", str(zip_path)], capture_output=True, text=True)
        if v.returncode != 0:
            raise SystemExit(f"error: {zip_path} does not validate:\n{v.stdout}{v.stderr}")
    return zip_path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=ROOT / "dist", help="folder for the zip (default: dist/)")
    ap.add_argument("--blender", default="", help="a Blender executable (default: the bpy module's extension tool)")
    ap.add_argument("--validate", action="store_true", help="validate the zip with the extension tool too")
    a = ap.parse_args()
    print(build(a.out, a.blender, a.validate))


if __name__ == "__main__":
    main()
