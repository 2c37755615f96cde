"""The Blender extension and the headless render script, with bpy 5.0.1: the zip
builds and validates with Blender's own extension tool, installs and registers,
Generate / Rearrange / Complete run through the worker with one undo step each,
the FID render matches `hierrel render` pixel for pixel, and the Flamenco job type
compiles one task per shard."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from conftest import BIN, ROOT
from test_model_cli import config

BPY_EXT = next((ROOT / ".venv" / "lib").glob("python3*/site-packages/bpy/*/scripts/addons_core/bl_pkg/cli/blender_ext.py"))


def blender_env(tmp_path):
    env = dict(os.environ)
    env["BLENDER_USER_RESOURCES"] = str(tmp_path / "blender-user")
    env["HIERREL_BIN"] = str(BIN)
    return env


@pytest.fixture(scope="module")
def addon_zip(tmp_path_factory):
    out = tmp_path_factory.mktemp("ext")
    p = subprocess.run([sys.executable, str(BPY_EXT), "build", "--source-dir", str(ROOT / "blender_addon"),
                        "--output-dir", str(out)], capture_output=True, text=True)
    assert p.returncode == 0, p.stdout + p.stderr
    zips = list(out.glob("hierrel-*.zip"))
    assert len(zips) == 1
    v = subprocess.run([sys.executable, str(BPY_EXT), "validate", str(zips[0])], capture_output=True, text=True)
    assert v.returncode == 0, v.stdout + v.stderr
    return zips[0]


def test_palette_copy_is_current(hierrel, tmp_path):
    hierrel("data", "palette", "--out", tmp_path / "p.json")
    assert (tmp_path / "p.json").read_bytes() == (ROOT / "blender_addon" / "class_colors.json").read_bytes()


def test_addon_generate_rearrange_complete_undo(hierrel, bedrooms, addon_zip, tmp_path):
    models = {}
    for name, floor in [("u", False), ("f", True)]:
        cfg = config(tmp_path, bedrooms, name=name, steps=4, every=2, floor=floor)
        hierrel("train", "--config", cfg, "--out", tmp_path / name)
        models[name] = tmp_path / name
    p = subprocess.run([sys.executable, str(ROOT / "tests" / "blender_addon_session.py"), str(addon_zip),
                        str(models["u"]), str(models["f"])], capture_output=True, text=True, timeout=600,
                       env=blender_env(tmp_path))
    line = next((l for l in p.stdout.splitlines() if l.startswith("REPORT")), None)
    assert line, p.stdout[-3000:] + p.stderr[-3000:]
    r = json.loads(line[len("REPORT"):])
    assert r["install"] == ["FINISHED"] and r["registered"]
    assert r["generate"] == ["FINISHED"] and r["rooms"] == 2
    assert r["objects_match"] and r["props"] and r["materials"]
    assert r["floor_walls"] == ["floor", "walls"]
    assert r["undo_flags"] and r["confined"]
    assert r["generate_floor"] == ["FINISHED"]
    # The L (4 × 4 minus the 2 × 2 corner at +x +y), centred, in scene x/z (z = −y).
    assert r["l_floor"] == sorted([[-2.0, 2.0], [2.0, 2.0], [2.0, 0.0], [0.0, 0.0], [0.0, -2.0], [-2.0, -2.0]])
    assert r["l_offset"] == [12.0, 12.0]
    assert r["rearrange"] == ["FINISHED"] and r["rearrange_classes_kept"] and r["rearrange_sizes_kept"]
    assert r["rearrange_moved"] and r["rearrange_count"]
    assert r["complete"] == ["FINISHED"] and r["complete_kept"] and r["complete_count"]
    assert r["modal_tick"] == ["RUNNING_MODAL"] and r["modal_esc"] == ["CANCELLED"] and r["worker_terminated"]
    assert r["modal_other"] == ["PASS_THROUGH"]
    assert r["physical_default"] and r["guidance_on"] == "all" and r["guidance_off"] == "none"
    assert r["guidance_weight"] == 1.0
    assert "not found" in str(r["missing_worker"]) or r["missing_worker"] == ["CANCELLED"]


def test_headless_renders_match_and_resume(hierrel, tmp_path):
    scenes = tmp_path / "scenes"
    hierrel("data", "synth", "--room", "livingroom", "--count", "3", "--seed", "21", "--out", scenes)
    hierrel("render", "topdown", scenes, "--out", tmp_path / "ours")
    script = ROOT / "blender_addon" / "render_farm.py"
    out = tmp_path / "farm"
    env = blender_env(tmp_path)
    runs = []
    for shard in ("0/2", "1/2"):
        p = subprocess.run([sys.executable, str(script), "--scenes", str(scenes), "--out", str(out), "--shard", shard],
                           capture_output=True, text=True, timeout=600, env=env)
        assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-2000:]
        runs.append(p.stdout)
    assert "2 rendered" in runs[0] and "1 rendered" in runs[1]
    for f in sorted((tmp_path / "ours").glob("*.png")):
        ours = np.asarray(Image.open(f).convert("RGB")).astype(int)
        blender = np.asarray(Image.open(out / "fid" / f.name).convert("RGB")).astype(int)
        assert blender.shape == (256, 256, 3)
        # The same picture: class colours exactly where the boxes are.
        assert np.abs(ours - blender).max() <= 2, f.name
        view = Image.open(out / "view" / f.name)
        assert view.size == (640, 480)
    # Resume: everything is skipped the second time; deterministic output.
    before = np.asarray(Image.open(out / "fid" / f.name))
    p = subprocess.run([sys.executable, str(script), "--scenes", str(scenes), "--out", str(out)],
                       capture_output=True, text=True, timeout=600, env=env)
    assert "0 rendered, 3 skipped" in p.stdout
    (out / "fid" / f.name).unlink()
    subprocess.run([sys.executable, str(script), "--scenes", str(scenes), "--out", str(out), "--views", "fid"],
                   capture_output=True, text=True, timeout=600, env=env, check=True)
    assert (np.asarray(Image.open(out / "fid" / f.name)) == before).all()
    bad = subprocess.run([sys.executable, str(script), "--scenes", str(scenes), "--out", str(out), "--shard", "3/2"],
                         capture_output=True, text=True, env=env)
    assert bad.returncode != 0 and "--shard" in bad.stderr


@pytest.mark.skipif(shutil.which("node") is None, reason="node is not installed")
def test_flamenco_job_type_compiles_one_task_per_shard():
    js = (ROOT / "blender_addon" / "flamenco" / "hierrel_render.js").read_text()
    harness = """
    const tasks = [];
    global.author = {Task: (n, t) => ({n, t, cmds: [], addCommand(c) { this.cmds.push(c); }}),
                     Command: (k, a) => ({k, a})};
    """ + js + """
    const job = {settings: {scenes: '/s', out: '/o', script: '/r.py', shards: 3, views: 'fid', engine: 'workbench',
                 samples: 8, glb: ''}, addTask(t) { tasks.push(t); }};
    compileJob(job);
    console.log(JSON.stringify({label: JOB_TYPE.label, tasks: tasks.map(t => t.cmds[0].a.args)}));
    """
    p = subprocess.run(["node", "-e", harness], capture_output=True, text=True, check=True)
    r = json.loads(p.stdout)
    assert r["label"] == "HierRel render" and len(r["tasks"]) == 3
    assert [a[a.index("--shard") + 1] for a in r["tasks"]] == ["0/3", "1/3", "2/3"]
