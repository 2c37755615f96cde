#!/usr/bin/env python3
"""Adds the engine, the shipped models and the FID backbone to the maturin wheel.

    bundle_wheel.py WHEEL --binary target/release/hierrel --models assets/models \
        --backbone .venv/share/hierrel/efficientnet-lite0.npz --out dist/

writes ``dist/<the same wheel name>`` holding, beside what maturin put there:

* ``hierrel/bin/hierrel`` — the engine, stripped, its rpath set to
  ``$ORIGIN/../../torch/lib`` (site-packages/hierrel/bin → site-packages/torch/lib,
  the ``torch`` wheel's libtorch) in place of the build machine's absolute one;
* ``hierrel/assets/models/<name>/…`` — every shipped model (the engine looks for
  ``assets/models`` above its executable);
* ``hierrel/share/hierrel/efficientnet-lite0.npz`` — the FID/KID/SCA backbone
  (``share/hierrel/`` above the executable);

with the extension module stripped, no ``__pycache__`` bytecode, and ``RECORD`` rewritten (sha256, urlsafe
base64 without padding, and size of every file, as the wheel spec requires).
Standard library only; needs ``strip`` and ``patchelf`` (the PyPI package, in the
project venv) on ``PATH`` or given by ``--strip`` / ``--patchelf``.
"""

from __future__ import annotations

import argparse
import base64
import csv
import hashlib
import io
import os
import re
import shutil
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path
from typing import NoReturn

RPATH = "$ORIGIN/../../torch/lib"
PACKAGE = "hierrel"
TORCH_REQUIREMENT = "torch==2.13.0"
# Fixed timestamps: the same inputs give the same wheel.
DATE = (2020, 1, 1, 0, 0, 0)


def fail(msg: str) -> NoReturn:
    sys.exit(f"bundle_wheel: {msg}")


def run(*cmd: str) -> str:
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        fail(f"{' '.join(cmd)} failed ({p.returncode}):\n{p.stderr}")
    return p.stdout


def tool(name: str, given: str | None) -> str:
    exe = given or shutil.which(name)
    if not exe:
        hint = " (pip install patchelf; it is in requirements.txt: make setup)" if name == "patchelf" else ""
        fail(f"`{name}` not found on PATH{hint}")
    return exe


def record_hash(data: bytes) -> str:
    return "sha256=" + base64.urlsafe_b64encode(hashlib.sha256(data).digest()).rstrip(b"=").decode()


def prepare_binary(src: Path, work: Path, strip: str, patchelf: str) -> bytes:
    """A stripped copy of the engine whose only rpath is RPATH."""
    dst = work / "hierrel"
    shutil.copyfile(src, dst)
    os.chmod(dst, 0o755)
    run(strip, "--strip-unneeded", str(dst))  # strip first: patchelf rewrites the layout last
    run(patchelf, "--set-rpath", RPATH, str(dst))
    got = run(patchelf, "--print-rpath", str(dst)).strip()
    if got != RPATH:
        fail(f"rpath of the bundled engine is {got!r}, not {RPATH!r}")
    dynamic = run("readelf", "-d", str(dst))
    for line in dynamic.splitlines():
        if "RPATH" in line or "RUNPATH" in line:
            if "/work" in line or RPATH not in line:
                fail(f"bundled engine keeps a build-machine rpath: {line.strip()}")
    if "libtorch" not in dynamic:
        fail(f"{src} does not link libtorch: is it the engine binary?")
    return dst.read_bytes()


def stripped_extension(data: bytes, work: Path, strip: str) -> bytes:
    p = work / "ext.so"
    p.write_bytes(data)
    run(strip, "--strip-unneeded", str(p))
    return p.read_bytes()


def check_metadata(text: str) -> None:
    reqs = re.findall(r"^Requires-Dist: *(.+)$", text, re.M)
    names = [re.split(r"[ ;<>=!~\[]", r, maxsplit=1)[0].lower() for r in reqs]
    if not any(r.replace(" ", "").startswith(TORCH_REQUIREMENT) for r in reqs):
        fail(f"METADATA does not require {TORCH_REQUIREMENT} (got {reqs}): see rust/hierrel-py/pyproject.toml")
    if "numpy" not in names:
        fail(f"METADATA does not require numpy (got {reqs})")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("wheel", type=Path, help="the wheel maturin built")
    ap.add_argument("--binary", type=Path, required=True, help="the engine (target/release/hierrel)")
    ap.add_argument("--models", type=Path, required=True, help="the shipped models (assets/models)")
    ap.add_argument("--backbone", type=Path, required=True, help="efficientnet-lite0.npz")
    ap.add_argument("--out", type=Path, required=True, help="folder for the finished wheel")
    ap.add_argument("--strip", default=None, help="the strip executable")
    ap.add_argument("--patchelf", default=None, help="the patchelf executable")
    a = ap.parse_args()

    for what, p in (("wheel", a.wheel), ("engine binary", a.binary), ("backbone", a.backbone)):
        if not p.is_file():
            fail(f"{what} {p} is missing")
    if not a.models.is_dir() or not any(a.models.glob("*/model.json")):
        fail(f"{a.models} holds no model (*/model.json)")
    strip, patchelf = tool("strip", a.strip), tool("patchelf", a.patchelf)

    # name-version.dist-info, from the wheel's file name (spec: the first two fields).
    name, version = a.wheel.name.split("-")[:2]
    dist_info = f"{name}-{version}.dist-info"
    record_name = f"{dist_info}/RECORD"

    files: dict[str, tuple[bytes, int]] = {}  # arcname -> (data, unix mode)
    with tempfile.TemporaryDirectory() as tmp, zipfile.ZipFile(a.wheel) as zin:
        work = Path(tmp)
        for info in zin.infolist():
            if info.is_dir() or info.filename == record_name:
                continue
            if "__pycache__/" in info.filename or info.filename.endswith(".pyc"):
                continue  # bytecode a source-tree run left in python/hierrel (pip compiles its own)
            if info.filename in files:
                fail(f"{a.wheel} holds {info.filename} twice")
            data = zin.read(info)
            mode = (info.external_attr >> 16) & 0o7777 or 0o644
            if re.fullmatch(rf"{PACKAGE}/_hierrel[^/]*\.so", info.filename):
                data = stripped_extension(data, work, strip)
            files[info.filename] = (data, mode)
        if f"{dist_info}/METADATA" not in files:
            fail(f"{a.wheel} has no {dist_info}/METADATA")
        check_metadata(files[f"{dist_info}/METADATA"][0].decode())
        if f"{PACKAGE}/__init__.py" not in files:
            fail(f"{a.wheel} has no {PACKAGE}/__init__.py")

        added: dict[str, tuple[bytes, int]] = {}
        added[f"{PACKAGE}/bin/hierrel"] = (prepare_binary(a.binary, work, strip, patchelf), 0o755)
        for f in sorted(a.models.rglob("*")):
            if f.is_file() and "__pycache__" not in f.parts:
                rel = f.relative_to(a.models).as_posix()
                added[f"{PACKAGE}/assets/models/{rel}"] = (f.read_bytes(), 0o644)
        added[f"{PACKAGE}/share/hierrel/{a.backbone.name}"] = (a.backbone.read_bytes(), 0o644)
        clash = sorted(set(added) & set(files))
        if clash:
            fail(f"{a.wheel} already holds {clash[:3]}")
        files.update(added)

    # dist-info last (the spec recommends it; RECORD at the very end).
    order = sorted(files, key=lambda n: (n.startswith(dist_info), n))
    record = io.StringIO()
    w = csv.writer(record, lineterminator="\n")
    for n in order:
        data, _ = files[n]
        w.writerow([n, record_hash(data), len(data)])
    w.writerow([record_name, "", ""])

    a.out.mkdir(parents=True, exist_ok=True)
    dst = a.out / a.wheel.name
    part = dst.with_name(dst.name + ".part")
    with zipfile.ZipFile(part, "w", zipfile.ZIP_DEFLATED, compresslevel=6) as zout:
        for n in order + [record_name]:
            data, mode = files[n] if n != record_name else (record.getvalue().encode(), 0o644)
            zi = zipfile.ZipInfo(n, DATE)
            zi.external_attr = (0o100000 | mode) << 16
            zi.compress_type = zipfile.ZIP_DEFLATED
            zout.writestr(zi, data)
    os.replace(part, dst)
    size = dst.stat().st_size
    print(f"bundle_wheel: {dst} ({size / 2**20:.1f} MiB; engine {len(added[f'{PACKAGE}/bin/hierrel'][0]) / 2**20:.1f} MiB, "
          f"{sum(1 for n in added if '/assets/models/' in n)} model files, backbone)")


if __name__ == "__main__":
    main()
