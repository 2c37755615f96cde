"""The Blender extension and the headless render script, with bpy 5.0.1: the zip
builds (scripts/build_addon.py: blender_addon/ plus engine.py and the request schema)
and validates with Blender's own extension tool, installs and registers, Generate /
Rearrange / Complete / Next Seed run through one `hierrel serve` engine with one undo
step each, rooms never overlap, the engine's failures are reported, the FID render
matches `hierrel render` pixel for pixel, and the Flamenco job type compiles one task
per shard."""

import json
import os
import shutil
import subprocess
import sys
import zipfile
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
    out = tmp_path_factory.mktemp("ext") / "dist"  # missing: the script creates it
    p = subprocess.run([sys.executable, str(ROOT / "scripts" / "build_addon.py"), "--out", str(out)],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stdout + p.stderr
    zips = list(out.glob("hierrel-*.zip"))
    assert len(zips) == 1 and p.stdout.strip() == str(zips[0])
    v = subprocess.run([sys.executable, str(BPY_EXT), "validate", str(zips[0])], capture_output=True, text=True)
    assert v.returncode == 0, v.stdout + v.stderr
    return zips[0]


def test_the_zip_carries_the_one_engine_client_and_the_schema(addon_zip):
    names = zipfile.ZipFile(addon_zip).namelist()
    z = zipfile.ZipFile(addon_zip)
    assert z.read("engine.py") == (ROOT / "rust" / "hierrel-py" / "python" / "hierrel" / "engine.py").read_bytes()
    assert z.read("request.schema.json") == (ROOT / "docs" / "schema" / "request.schema.json").read_bytes()
    assert not any("__pycache__" in n for n in names)
    # No copy in the tree: from a checkout the add-on loads the package's engine.py.
    assert not (ROOT / "blender_addon" / "engine.py").exists()
    assert not (ROOT / "blender_addon" / "request.schema.json").exists()
    code = ("import sys; sys.path.insert(0, sys.argv[1]); from blender_addon import backend; "
            "print(backend.engine.__file__); print(backend.schema_default('steps'))")
    p = subprocess.run([sys.executable, "-c", code, str(ROOT)], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr[-2000:]
    lines = p.stdout.strip().splitlines()
    assert Path(lines[-2]) == ROOT / "rust" / "hierrel-py" / "python" / "hierrel" / "engine.py"
    assert int(lines[-1]) == json.loads((ROOT / "docs" / "schema" / "request.schema.json").read_text())[
        "properties"]["steps"]["default"]


def test_one_binary_finder_for_the_package_and_the_addon():
    # worker.py and the add-on use engine.find_binary; no second copy of the search.
    for f in [*(ROOT / "blender_addon").rglob("*.py"), ROOT / "rust" / "hierrel-py" / "python" / "hierrel" / "worker.py"]:
        text = f.read_text()
        assert '"target" / "release"' not in text and 'which("hierrel")' not in text, f


def test_palette_copy_is_current(hierrel, tmp_path):
    hierrel("data", "palette", "--out", tmp_path / "p.json")
    assert (tmp_path / "p.json").read_bytes() == (ROOT / "blender_addon" / "class_colors.json").read_bytes()


def test_addon_generate_rearrange_complete_next_seed_undo(hierrel, bedrooms, addon_zip, tmp_path):
    models = {}
    for name, floor in [("u", False), ("f", True)]:
        cfg = config(tmp_path, bedrooms, name=name, steps=4, every=2, floor=floor)
        hierrel("train", "--config", cfg, "--out", tmp_path / name)
        models[name] = tmp_path / name
    env = blender_env(tmp_path)
    (tmp_path / "tmp").mkdir()
    env["TMPDIR"] = str(tmp_path / "tmp")
    p = subprocess.run([sys.executable, str(ROOT / "tests" / "blender_addon_session.py"), str(addon_zip),
                        str(models["u"]), str(models["f"]), str(tmp_path)], capture_output=True, text=True,
                       timeout=900, env=env)
    line = next((ln for ln in p.stdout.splitlines() if ln.startswith("REPORT")), None)
    assert line, p.stdout[-3000:] + p.stderr[-3000:]
    r = json.loads(line[len("REPORT"):])
    assert r["install"] == ["FINISHED"] and r["registered"]
    # engine.py is the zip's (beside the add-on), the sidebar's defaults the schema's.
    assert "blender-user" in r["engine_module"] and r["schema_defaults"]
    assert r["generate"] == ["FINISHED"] and r["rooms"] == 2
    assert r["objects_match"] and r["props"] and r["materials"]
    assert r["floor_walls"] == ["floor", "walls"]
    assert r["recipe"]["index"] == 0 and r["recipe"]["request"]["seed"] == 3
    assert r["recipe"]["request"]["model"] == str((tmp_path / "u").resolve())
    assert r["undo_flags"] and r["confined"]
    assert r["generate_floor"] == ["FINISHED"]
    # The L (4 × 4 minus the 2 × 2 corner at +x +y), centred, in scene x/z (z = −y).
    assert r["l_floor"] == sorted([[-2.0, 2.0], [2.0, 2.0], [2.0, 0.0], [0.0, 0.0], [0.0, -2.0], [-2.0, -2.0]])
    assert r["l_offset"] == [12.0, 12.0]
    # Candidates and new rooms go beside the others: at least 1 m between floors.
    assert r["generate_3"] == ["FINISHED"] and r["rooms_after_3"] == 6
    assert r["least_gap"] >= 1.0 and r["after_esc_gap"] >= 1.0 and r["after_kill9_gap"] >= 1.0, r
    # The sidebar on dining room without a model: the room's stored model is used.
    assert r["rearrange"] == ["FINISHED"] and r["rearrange_classes_kept"] and r["rearrange_sizes_kept"]
    assert r["rearrange_moved"] and r["rearrange_count"]
    assert r["rearrange_recipe_model"] == str((tmp_path / "u").resolve())
    assert r["complete"] == ["FINISHED"] and r["complete_kept"] and r["complete_count"]
    # One engine process for every press.
    assert r["one_engine"]
    # Next Seed: one operator call, the room replaced where it was, seed + 1, one undo step.
    assert r["next_seed"] == ["FINISHED"] and r["next_seed_seed"] == [3, 4] and r["next_seed_same_model"]
    assert r["next_seed_replaced"] and r["next_seed_location"] and r["next_seed_rooms"]
    assert r["undo_restores"] and r["redo_next_seed"]
    # A 0.2 m floor: the engine's refusal, naming the size, reaches the user.
    assert "0.20 × 0.20 m" in str(r["tiny_floor"]) and r["tiny_floor_no_room"], r["tiny_floor"]
    # Esc kills the engine, kill -9 too; the next press starts a new one and works.
    assert r["modal_first"] == "running" and r["modal_tick"] == ["RUNNING_MODAL"] and r["modal_esc"] == ["CANCELLED"]
    assert r["engine_killed"] and r["modal_other"] == ["PASS_THROUGH"]
    assert r["after_esc"] == ["FINISHED"] and r["after_esc_new_engine"]
    assert r["after_kill9"] == ["FINISHED"] and r["after_kill9_new_engine"]
    assert r["physical_default"] and r["guidance_on"] == {"mode": "all"} and r["guidance_off"] == {"mode": "none"}
    assert r["guidance_weighted"] == {"mode": "all", "collision_weight": 2.0, "floor_weight": 2.0, "door_weight": 2.0}
    # Check: found, path, version.
    st = r["check_status"]
    assert r["check"] == ["FINISHED"] and st["found"] and st["path"] == str(BIN) and st["protocol"] == 1
    assert st["version"] and "error" not in st
    assert "no rooms" in str(r["empty"]) and "0 room(s)" not in str(r["empty"]) and r["empty_no_room"]
    assert r["check_fake"] == ["FINISHED"] and r["check_fake_version"] == "fake"
    assert "not found or not executable: /nonexistent/hierrel" in str(r["missing_engine"])
    assert "not found" in str(r["check_missing"])
    assert "tried" in str(r["nothing_found"]) and "$HIERREL_BIN" in str(r["nothing_found"])
    assert r["restart"] == ["FINISHED"] and r["unregister_stops"] == 0
    assert r["temp_left"] == []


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
