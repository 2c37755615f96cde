"""The one installable package (scripts/build_wheel.sh): the `hierrel` wheel carries
the engine (hierrel/bin/hierrel, rpath $ORIGIN/../../torch/lib), the shipped models
and the FID backbone beside the Python API, and works in a fresh venv that has the
torch wheel.

The fresh venv gets this checkout's torch, numpy and the nvidia libraries as
symlinks in its own site-packages (nothing is downloaded), so `torch/lib` sits
beside the installed `hierrel/` and the relative rpath must do the work; the wheel
goes in with `pip install --no-deps --no-index`.

Cost (2-core machine): about 20 s when target/ is warm (`make py-install` or an
earlier wheel: the maturin build is then ~5 s, bundling the 58 MiB wheel ~5 s, the
engine runs ~6 s); a cold target/ adds ~5 min for the extension's crates. Needs
`make build` (the engine) and `make setup` (maturin, patchelf, the backbone), as
`make test` does."""

import csv
import base64
import hashlib
import importlib.util
import io
import json
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from conftest import BIN, ROOT

RPATH = "$ORIGIN/../../torch/lib"
# The build venv's site-packages: where torch lives (found without importing it).
_TORCH = importlib.util.find_spec("torch")
assert _TORCH is not None and _TORCH.origin is not None, "torch is not installed in this venv"
BUILD_SITE = Path(_TORCH.origin).parent.parent
CLEAN_ENV = {"PATH": "/usr/bin:/bin", "HOME": os.environ.get("HOME", "/root"), "LANG": "C.UTF-8"}


def run(cmd, **kw):
    kw.setdefault("env", CLEAN_ENV)
    p = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, **kw)
    if p.returncode != 0:
        raise AssertionError(f"{' '.join(map(str, cmd))} failed ({p.returncode}):\n{p.stdout}\n{p.stderr}")
    return p


@pytest.fixture(scope="module")
def wheel(tmp_path_factory):
    if not BIN.exists():
        pytest.fail(f"{BIN} is missing: run `make build` first (make test does)")
    out = tmp_path_factory.mktemp("dist")
    env = {**os.environ, "VIRTUAL_ENV": str(ROOT / ".venv")}
    run(["bash", ROOT / "scripts" / "build_wheel.sh", out], env=env)
    wheels = list(out.glob("hierrel-*.whl"))
    assert len(wheels) == 1, wheels
    return wheels[0]


def link_torch(site: Path) -> None:
    """torch, numpy and the native libraries torch's libs load by $ORIGIN rpaths
    (nvidia/, *.libs), with their dist-info, as symlinks into ``site``."""
    names = ["torch", "numpy", "nvidia", "torch.libs", "numpy.libs"]
    for n in names:
        if (BUILD_SITE / n).exists():
            (site / n).symlink_to(BUILD_SITE / n)
    for d in BUILD_SITE.glob("*.dist-info"):
        if d.name.split("-")[0] in ("torch", "numpy") or d.name.startswith("nvidia_"):
            (site / d.name).symlink_to(d)


@pytest.fixture(scope="module")
def venv(wheel, tmp_path_factory):
    v = tmp_path_factory.mktemp("venv")
    # No ensurepip (seconds): the checkout's pip installs into it (pip --python).
    run([sys.executable, "-m", "venv", "--without-pip", v])
    py = v / "bin" / "python"
    site = Path(run([py, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"]).stdout.strip())
    assert site.is_dir() and site != BUILD_SITE
    link_torch(site)
    run([sys.executable, "-m", "pip", "--python", py, "install", "--quiet", "--no-deps", "--no-index", wheel],
        env={**CLEAN_ENV, "PIP_DISABLE_PIP_VERSION_CHECK": "1"})
    return v, site


def test_wheel_contents_and_record(wheel):
    with zipfile.ZipFile(wheel) as z:
        names = z.namelist()
        dist_info = next(n.split("/")[0] for n in names if n.endswith(".dist-info/METADATA"))
        meta = z.read(f"{dist_info}/METADATA").decode()
        assert "Requires-Dist: torch==2.13.0" in meta and "Requires-Dist: numpy" in meta
        entry_points = z.read(f"{dist_info}/entry_points.txt").decode().replace(" ", "")
        assert "[console_scripts]\nhierrel=hierrel._cli:main" in entry_points, entry_points
        for n in ["hierrel/bin/hierrel", "hierrel/share/hierrel/efficientnet-lite0.npz",
                  "hierrel/assets/models/bedroom-uncond/model.json", "hierrel/_cli.py", "hierrel/__init__.py"]:
            assert n in names, n
        assert not [n for n in names if "__pycache__" in n or n.endswith(".pyc")]
        assert (z.getinfo("hierrel/bin/hierrel").external_attr >> 16) & 0o111, "the engine is not executable"
        shipped = {p.relative_to(ROOT / "assets" / "models").as_posix()
                   for p in (ROOT / "assets" / "models").rglob("*") if p.is_file()}
        assert {n.removeprefix("hierrel/assets/models/") for n in names
                if n.startswith("hierrel/assets/models/")} == shipped
        # RECORD: every file but itself, with its sha256 (urlsafe b64, no padding) and size.
        rows = list(csv.reader(io.StringIO(z.read(f"{dist_info}/RECORD").decode())))
        assert sorted(r[0] for r in rows) == sorted(n for n in names if not n.endswith("/"))
        for path, digest, size in rows:
            if path == f"{dist_info}/RECORD":
                assert digest == size == ""
                continue
            data = z.read(path)
            want = base64.urlsafe_b64encode(hashlib.sha256(data).digest()).rstrip(b"=").decode()
            assert digest == f"sha256={want}" and int(size) == len(data), path


def test_installed_engine_links_torch_by_relative_rpath(venv):
    v, site = venv
    exe = site / "hierrel" / "bin" / "hierrel"
    assert exe.is_file() and os.access(exe, os.X_OK)
    dynamic = run(["readelf", "-d", exe]).stdout
    paths = [ln.split("[", 1)[1].rstrip("]") for ln in dynamic.splitlines() if "RPATH" in ln or "RUNPATH" in ln]
    assert paths == [RPATH], paths
    assert "/work" not in dynamic and str(ROOT) not in dynamic
    assert "symtab" not in run(["readelf", "-S", exe]).stdout, "the engine is not stripped"
    ldd = run(["ldd", exe]).stdout  # CLEAN_ENV: no LD_LIBRARY_PATH
    assert "not found" not in ldd, ldd
    found = {}  # library -> the path it resolved to, normalised (symlinks kept)
    for line in ldd.splitlines():
        name, _, rest = line.strip().partition(" => ")
        if rest.startswith("/"):
            found[name] = rest.split(" (")[0]
    for name in ("libtorch_cpu.so", "libc10.so"):
        # Through the relative rpath, to the new venv's torch/lib.
        assert found.get(name) == f"{site}/hierrel/bin/../../torch/lib/{name}", (name, found.get(name), ldd)
    for name, p in found.items():  # libtorch's own deps (libgomp, nvidia/...) from there too
        if "torch/lib" in p:
            assert Path(os.path.normpath(p)).is_relative_to(site), (name, p)
    assert str(BUILD_SITE) not in ldd and str(ROOT) not in ldd, ldd


def test_console_script_generates_with_bundled_models(venv, tmp_path):
    v, site = venv
    work = tmp_path / "elsewhere"  # no assets/ or .venv/ here: the wheel's own are used
    work.mkdir()
    out = work / "X"
    run([v / "bin" / "hierrel", "generate", "--room", "bedroom", "--count", "2", "--out", out], cwd=work)
    rooms = [json.loads(f.read_text()) for f in sorted(out.glob("bedroom-uncond_*.json"))]
    assert len(rooms) == 2 and all(r["room_type"] == "bedroom" and r["objects"] for r in rooms)
    assert len(list(out.glob("bedroom-uncond_*.png"))) == 2 and (out / "settle.json").is_file()
    # The backbone from the wheel's share/hierrel/ (the default FID/KID/SCA backbone).
    ev = work / "eval"
    run([v / "bin" / "hierrel", "eval", "--generated", out, "--reference", out, "--reference-split", "all",
         "--out", ev], cwd=work)
    m = json.loads((ev / "metrics.json").read_text())
    assert m["backbone"] and "EfficientNet-Lite0" in m["backbone"], m["backbone"]
    npz = site / "hierrel" / "share" / "hierrel" / "efficientnet-lite0.npz"
    npz.rename(npz.with_suffix(".away"))  # ... and from nowhere else
    try:
        p = subprocess.run([v / "bin" / "hierrel", "eval", "--generated", out, "--reference", out,
                            "--reference-split", "all", "--out", work / "eval2"],
                           capture_output=True, text=True, env=CLEAN_ENV, cwd=work)
        assert p.returncode == 1 and "weights not found" in p.stderr, p.stderr
    finally:
        npz.with_suffix(".away").rename(npz)
    # A missing engine is a clear error, not a traceback.
    (site / "hierrel" / "bin" / "hierrel").rename(site / "hierrel" / "bin" / "hidden")
    try:
        p = subprocess.run([v / "bin" / "hierrel", "--version"], capture_output=True, text=True, env=CLEAN_ENV, cwd=work)
        assert p.returncode == 127 and "engine binary is missing" in p.stderr and "Traceback" not in p.stderr, p.stderr
    finally:
        (site / "hierrel" / "bin" / "hidden").rename(site / "hierrel" / "bin" / "hierrel")


def test_python_api_finds_the_bundled_engine(venv, tmp_path):
    v, site = venv
    code = ("import hierrel, sys; from hierrel.engine import find_binary; "
            "print(hierrel.__file__); print(find_binary()); "
            "print(len(hierrel.synthesize('bedroom', 2, seed=1)[0].positions))")
    p = run([v / "bin" / "python", "-c", code], cwd=tmp_path)
    init, found, n = p.stdout.split()
    assert Path(init) == site / "hierrel" / "__init__.py"
    assert Path(found) == site / "hierrel" / "bin" / "hierrel"
    assert int(n) > 0
    # Generation through the Python API runs the bundled engine (hierrel serve).
    code = ("import hierrel; e = hierrel.Engine(); print(e.version()['protocol']); e.close(); "
            "r = hierrel.generate(room='bedroom', count=1, seed=2); print(r[0].room_type, len(r[0]))")
    protocol, room, n = run([v / "bin" / "python", "-c", code], cwd=tmp_path).stdout.split()
    assert int(protocol) >= 1 and room == "bedroom" and int(n) > 0
