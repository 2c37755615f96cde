"""End-to-end tests of `hierrel train`, `generate` and `model` on tiny configs:
a kill -9 in the middle of training and the resume, the four generation tasks,
the shipped models, and the errors users meet."""

import json
import math
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from PIL import Image

from conftest import BIN, ROOT

TINY = """
name = "{name}"
[data]
room = "bedroom"
dataset = "{data}"
[model]
floor_conditioned = {floor}
diffusion_steps = 100
[model.denoiser]
part_dim = 16
base = 16
mults = [1]
blocks = 1
heads = 2
embed = 16
groups = 4
[train]
steps = {steps}
batch = 8
lr = 1e-3
checkpoint_every = {every}
threads = 1
ema_decay = 0.99
[losses]
o2r = 0.025
o2o = 0.05
c2c = 0.04
iou = "exact"
"""


def config(tmp_path, bedrooms, name="tiny", steps=8, every=4, floor=False):
    p = tmp_path / f"{name}.toml"
    p.write_text(TINY.format(name=name, data=bedrooms, floor=str(floor).lower(), steps=steps, every=every))
    return p


def log_steps(run):
    return [json.loads(ln)["step"] for ln in (run / "log.jsonl").read_text().splitlines() if ln.strip()]


def test_kill_minus_9_then_resume_continues_the_curve(hierrel, bedrooms, tmp_path):
    cfg = config(tmp_path, bedrooms, steps=400, every=25)
    run = tmp_path / "run"
    env = {"PATH": "/usr/bin:/bin", "HOME": os.environ.get("HOME", "/root")}
    p = subprocess.Popen([str(BIN), "train", "--config", str(cfg), "--out", str(run)], env=env,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    deadline = time.time() + 120
    while time.time() < deadline:
        card = run / "checkpoint" / "model.json"
        if card.exists() and json.loads(card.read_text())["step"] >= 50:
            break
        time.sleep(0.05)
    p.send_signal(signal.SIGKILL)
    p.wait()
    assert p.returncode == -signal.SIGKILL
    killed_at = json.loads((run / "checkpoint" / "model.json").read_text())["step"]
    assert 50 <= killed_at < 400
    # No half-written checkpoint is ever left as the checkpoint.
    assert (run / "checkpoint" / "model.safetensors").stat().st_size > 0
    # With a weight EMA (the shipped configs' setting) the raw weights that resume continues from are there too.
    assert (run / "checkpoint" / "training_weights.safetensors").stat().st_size > 0
    # A pack of the killed run carries the log up to its checkpoint, not the steps after it.
    hierrel("model", "pack", run, "--out", tmp_path / "packed")
    assert log_steps(tmp_path / "packed") == list(range(1, killed_at + 1))
    # Without --resume the folder is protected.
    r = hierrel("train", "--config", cfg, "--out", run, check=False)
    assert r.returncode != 0 and "--resume" in r.stderr
    hierrel("train", "--config", cfg, "--out", run, "--resume")
    steps = log_steps(run)
    assert steps == list(range(1, 401)), "the resumed log must continue the old one without gaps or repeats"
    assert json.loads((run / "checkpoint" / "model.json").read_text())["step"] == 400
    png = Image.open(run / "loss.png")
    assert png.size == (720, 420)


@pytest.fixture(scope="module")
def tiny_models(hierrel, bedrooms, tmp_path_factory):
    d = tmp_path_factory.mktemp("models")
    out = {}
    for name, floor in [("u", False), ("f", True)]:
        cfg = config(d, bedrooms, name=name, steps=6, every=3, floor=floor)
        hierrel("train", "--config", cfg, "--out", d / name)
        hierrel("model", "pack", d / name, "--out", d / f"{name}-packed")
        out[name] = d / f"{name}-packed"
    return out


def scenes_in(d):
    return sorted(p for p in Path(d).glob("*.json") if p.name != "settle.json")


def test_generate_tasks_write_scenes_and_renders(hierrel, bedrooms, tiny_models, tmp_path):
    u, f = tiny_models["u"], tiny_models["f"]
    a, b = tmp_path / "a", tmp_path / "b"
    hierrel("generate", "--model", u, "--count", "4", "--seed", "5", "--steps", "10", "--out", a)
    hierrel("generate", "--model", u, "--count", "4", "--seed", "5", "--steps", "10", "--batch", "1", "--out", b)
    files = scenes_in(a)
    assert len(files) == 4 and (a / "sheet.png").exists()
    for fa in files:
        sa, sb = json.loads(fa.read_text()), json.loads((b / fa.name).read_text())
        assert sa["format"] == "hierrel.scene" and sa["room_type"] == "bedroom"
        assert [o["class"] for o in sa["objects"]] == [o["class"] for o in sb["objects"]]
        assert Image.open(fa.with_suffix(".png")).size[1] == 420
    # DDPM (all steps) also works.
    hierrel("generate", "--model", u, "--count", "1", "--sampler", "ddpm", "--no-render", "--out", tmp_path / "p")
    # Rearrangement keeps the objects, completion keeps the given ones.
    src = json.loads((Path(bedrooms) / "scenes.json").read_text())["scenes"][0]
    given = tmp_path / "given.json"
    given.write_text(json.dumps({**src, "format": "hierrel.scene", "version": 1}))
    hierrel("generate", "--model", u, "--count", "2", "--objects", given, "--out", tmp_path / "r")
    for fr in scenes_in(tmp_path / "r"):
        objs = json.loads(fr.read_text())["objects"]
        assert [(o["class"], o["size"]) for o in objs] == [(o["class"], o["size"]) for o in src["objects"]]
    hierrel("generate", "--model", u, "--count", "2", "--keep", given, "--out", tmp_path / "c")
    for fc in scenes_in(tmp_path / "c"):
        objs = json.loads(fc.read_text())["objects"]
        assert objs[: len(src["objects"])] == src["objects"]
    # Floor-conditioned: the floor of the given room is the generated room's floor.
    hierrel("generate", "--model", f, "--count", "2", "--floor", given, "--out", tmp_path / "fl")
    for ff in scenes_in(tmp_path / "fl"):
        assert json.loads(ff.read_text())["floor"] == src["floor"]


def test_generate_errors_are_clear(hierrel, bedrooms, tiny_models, tmp_path):
    u, f = tiny_models["u"], tiny_models["f"]
    cases = [
        (["--model", "no-such-model"], "no shipped model"),
        (["--model", f], "floor-conditioned"),
        (["--model", u, "--room", "livingroom"], "generates bedroom"),
        (["--model", u, "--keep", tmp_path / "missing.json"], "missing.json"),
        (["--model", u, "--collision-weight=-1"], "collision_weight"),
        (["--model", u, "--floor-weight", "nan"], "floor_weight"),
        (["--model", u, "--steps", "10", "--guidance-steps", "11"], "last_steps"),
        (["--model", u, "--guidance", "floor"], "unconditional"),
        (["--model", u, "--guidance-clip", "0"], "clip_m"),
    ]
    for args, needle in cases:
        r = hierrel("generate", *args, "--out", tmp_path / "x", check=False)
        assert r.returncode == 1 and needle in r.stderr, (args, r.stderr)
    # An unknown guidance mode or sampler is a usage error (clap's exit status 2) naming the choices.
    for flag, value, choice in [("--guidance", "strong", "collision"), ("--sampler", "euler", "ddpm")]:
        r = hierrel("generate", "--model", u, flag, value, "--out", tmp_path / "x", check=False)
        assert r.returncode == 2 and flag in r.stderr and choice in r.stderr, r.stderr
    bad = tmp_path / "bad.toml"
    bad.write_text(TINY.format(name="t", data=bedrooms, floor="false", steps=2, every=1).replace("lr = 1e-3", "lr = 'fast'"))
    r = hierrel("train", "--config", bad, "--out", tmp_path / "t", check=False)
    assert r.returncode == 1 and "bad.toml" in r.stderr and "lr" in r.stderr, r.stderr


def test_guidance_is_on_by_default_and_none_is_raw(hierrel, bedrooms, tiny_models, tmp_path):
    u, f = tiny_models["u"], tiny_models["f"]
    def run(out, *extra):
        return hierrel("generate", "--model", u, "--count", "4", "--seed", "3", "--steps", "10",
                       "--no-render", *extra, "--out", tmp_path / out)

    r = run("g")
    assert "guidance all + settle" in r.stdout, r.stdout
    report = json.loads((tmp_path / "g" / "settle.json").read_text())
    assert report["format"] == "hierrel.settle" and len(report["rooms"]) == 4
    assert all(len(room["moved_m"]) >= 0 and room["max_moved_m"] >= 0 for room in report["rooms"])
    # The settle step leaves no collision under the Col_obj rule (eval reads settle.json too).
    m = tmp_path / "m"
    hierrel("eval", "--generated", tmp_path / "g", "--reference", bedrooms, "--reference-split", "all",
            "--geometric-only", "--out", m)
    metrics = json.loads((m / "metrics.json").read_text())
    resolved = sum(1 for room in report["rooms"] if not (room["collisions_left"] or room["outside_left"] or room["door_left"]))
    if resolved == 4:
        assert metrics["col_obj"] == 0.0
    assert metrics["settle"]["max_moved_m"] == report["max_moved_m"]
    assert (m / "side_by_side.png").exists() and "What a designer checks" in (m / "metrics.md").read_text()
    # --guidance none: raw samples, no settle report, the same twice.
    run("n1", "--guidance", "none")
    run("n2", "--guidance", "none")
    assert not (tmp_path / "n1" / "settle.json").exists()
    for a in scenes_in(tmp_path / "n1"):
        assert a.read_bytes() == (tmp_path / "n2" / a.name).read_bytes()
    # Floor-conditioned with floor guidance only: runs, reports.
    src = json.loads((Path(bedrooms) / "scenes.json").read_text())["scenes"][0]
    given = tmp_path / "given.json"
    given.write_text(json.dumps({**src, "format": "hierrel.scene", "version": 1}))
    hierrel("generate", "--model", f, "--count", "2", "--floor", given, "--guidance", "floor", "--no-render",
            "--out", tmp_path / "fl")
    assert (tmp_path / "fl" / "settle.json").exists()
    hierrel("eval", "--generated", tmp_path / "fl", "--reference", bedrooms, "--reference-split", "all",
            "--geometric-only", "--floor-conditioned", "--out", tmp_path / "fm")
    assert json.loads((tmp_path / "fm" / "metrics.json").read_text())["wall"] is not None
    # Raw floor-conditioned samples keep the floor-support clamp: every footprint inside
    # the floor's bounding box; --floor-clamp false gives the network's positions.
    xs, zs = zip(*(p for poly in src["floor"]["polygons"] for p in poly))
    for clamp in ("true", "false"):
        hierrel("generate", "--model", f, "--count", "8", "--floor", given, "--guidance", "none", "--no-render",
                "--floor-clamp", clamp, "--out", tmp_path / f"clamp-{clamp}")
    def overshoot(room_file):
        worst = 0.0
        for o in json.loads(room_file.read_text())["objects"]:
            (x, _, z), (hx, _, hz), yaw = o["position"], o["size"], o["yaw"]
            ex = abs(math.cos(yaw)) * hx + abs(math.sin(yaw)) * hz
            ez = abs(math.sin(yaw)) * hx + abs(math.cos(yaw)) * hz
            if 2 * ex <= max(xs) - min(xs) and 2 * ez <= max(zs) - min(zs):
                worst = max(worst, min(xs) - (x - ex), (x + ex) - max(xs), min(zs) - (z - ez), (z + ez) - max(zs))
        return worst
    assert max(overshoot(r) for r in scenes_in(tmp_path / "clamp-true")) < 2e-3
    assert max(overshoot(r) for r in scenes_in(tmp_path / "clamp-false")) > 0.05
    # The wall snap: training wrote the wall classes into the floor card; `model walls`
    # measures them again (for an older card), refusing an unconditional model and a
    # missing data set by name; --wall-snap false is accepted.
    assert "double_bed" in json.loads((f / "model.json").read_text())["walls"]
    again = tmp_path / "f-walls"
    shutil.copytree(f, again)
    card = json.loads((again / "model.json").read_text())
    del card["walls"]
    (again / "model.json").write_text(json.dumps(card))
    out = hierrel("model", "walls", again, "--data", bedrooms).stdout
    assert "wall classes" in out and "double_bed" in json.loads((again / "model.json").read_text())["walls"], out
    r = hierrel("model", "walls", tiny_models["u"], "--data", bedrooms, check=False)
    assert r.returncode == 1 and "model.json" in r.stderr and "floor_conditioned" in r.stderr, r.stderr
    r = hierrel("model", "walls", again, "--data", tmp_path / "no-data", check=False)
    assert r.returncode == 1 and "no-data" in r.stderr, r.stderr
    hierrel("generate", "--model", f, "--count", "2", "--floor", given, "--guidance", "none", "--no-render",
            "--wall-snap", "false", "--out", tmp_path / "unsnapped")
    assert len(scenes_in(tmp_path / "unsnapped")) == 2


SHIPPED = [f"{room}-{kind}{v}" for room in ("bedroom", "livingroom", "diningroom")
           for kind in ("uncond", "floor") for v in ("", "-baseline")]


def test_shipped_models_load_and_generate(hierrel, tmp_path):
    missing = [n for n in SHIPPED if not (ROOT / "assets" / "models" / n / "model.json").exists()]
    assert not missing, f"shipped models missing: {missing}"
    for n in SHIPPED:
        card = json.loads((ROOT / "assets" / "models" / n / "model.json").read_text())
        assert card["name"] == n and card["step"] > 0
        # Floor models carry their data's wall classes (the wall snap), unconditional ones none.
        assert bool(card.get("walls")) == ("-floor" in n), n
        for f in ("config.toml", "log.jsonl", "loss.png", "model.safetensors"):
            assert (ROOT / "assets" / "models" / n / f).exists(), (n, f)
    info = hierrel("model", "info", "bedroom-uncond").stdout
    # The x0 bedroom pair (SNR-in-[1, 5] weights): the transformer denoiser, 30 k steps and 10 k more.
    assert "2033918 parameters, preset transformer" in info and "x0-prediction" in info, info
    assert "trained: 10000 steps, 40000 in all (warm-started from bedroom-uncond (30000 steps))" in info, info
    # A warm-started model counts the steps of the models it began from (model.json's warm_starts).
    info = hierrel("model", "info", "bedroom-floor").stdout
    assert "trained: 8000 steps, 38000 in all (warm-started from bedroom-uncond (30000 steps))" in info, info
    out = tmp_path / "g"
    hierrel("generate", "--room", "livingroom", "--count", "3", "--seed", "1", "--out", out)
    assert len(scenes_in(out)) == 3


def test_model_loss_measures_held_out_against_training_rooms(hierrel, tmp_path):
    # The shipped living pair on its data's test rooms and as many training rooms, at fixed
    # noise: the unconditional model generalises (docs/results.md, "The held-out loss").
    r = hierrel("model", "loss", "livingroom-uncond", "livingroom-floor", "--json", "--by-time")
    rows = [json.loads(line) for line in r.stdout.splitlines()]
    assert [row["model"] for row in rows] == ["livingroom-uncond", "livingroom-floor"], r.stdout
    for row in rows:
        assert row["step"] > 0 and 0 < row["training"] < 1 and 0 < row["held_out"] < 1, row
        assert math.isclose(row["gap"], row["held_out"] / row["training"] - 1, rel_tol=1e-9), row
        # The quarters of the schedule hold a quarter of the samples each (their own
        # noise): their mean is the whole probe's loss, and the loss grows with the noise.
        quarters = row["by_time"]
        assert [q["t"] for q in quarters] == ["t 0-250", "t 250-500", "t 500-750", "t 750-1000"], quarters
        for key in ("held_out", "training"):
            assert math.isclose(sum(q[key] for q in quarters) / 4, row[key], rel_tol=0.03), (key, row)
            assert quarters[0][key] < quarters[3][key], (key, quarters)
    assert abs(rows[0]["gap"]) < 0.05, rows[0]
    table = hierrel("model", "loss", "livingroom-uncond").stdout
    assert "held-out" in table and "livingroom-uncond" in table, table
    # Fixed noise: the second measurement prints the first one's number.
    assert f"{rows[0]['held_out']:.6f}" in table, (table, rows[0])
    r = hierrel("model", "loss", str(tmp_path / "nowhere"), check=False)
    assert r.returncode != 0 and "nowhere" in r.stderr, r.stderr


def test_ablation_configs_are_valid():
    # Every variant of every ablation script writes a configuration the trainer accepts.
    script = str(ROOT / "examples" / "paper_ablation.sh")
    v3 = {**os.environ, "PAPER_DRY": "1", "BASE": "examples/ablation/bedroom-finetune.toml"}
    for kind in ("losses", "o2o", "form", "align"):
        p = subprocess.run(["bash", script, kind, "livingroom"],
                           capture_output=True, text=True, env={**os.environ, "PAPER_DRY": "1"})
        assert p.returncode == 0, p.stderr
        assert p.stdout.count(": ok (") >= 3, p.stdout
        # The version-3 base: its box-IoU term and warm start reach every variant.
        p = subprocess.run(["bash", script, kind, "bedroom"], capture_output=True, text=True, env=v3)
        assert p.returncode == 0 and p.stdout.count(": ok (") >= 3, p.stderr
    cfg = (ROOT / "out" / "paper" / "form" / "bedroom-finetune" / "mse" / "config.toml").read_text()
    assert 'form = "mse"' in cfg and "collision = 0.5" in cfg and "alpha_bar_weight = true" in cfg, cfg
    init = next(ln for ln in cfg.splitlines() if ln.startswith("init_from"))
    assert init == f'init_from = "{ROOT / "runs" / "bedroom-uncond-baseline-v3-epsilon"}"', init
    wrong = subprocess.run(["bash", script, "losses", "livingroom"], capture_output=True, text=True, env=v3)
    assert wrong.returncode == 2 and "field 'data.room' is 'bedroom', expected 'livingroom'" in wrong.stderr, wrong.stderr
    for cfg_path in sorted((ROOT / "examples" / "ablation").glob("*.toml")):
        r = subprocess.run([str(BIN), "train", "--config", str(cfg_path), "--check"], capture_output=True, text=True)
        assert r.returncode == 0 and ": ok (" in r.stdout, r.stderr
    for cfg in sorted((ROOT / "examples" / "configs").glob("*.toml")):
        r = subprocess.run([str(BIN), "train", "--config", str(cfg), "--check"], capture_output=True, text=True)
        assert r.returncode == 0 and ": ok (" in r.stdout, r.stderr


def test_study_snapshots_and_curves(hierrel, bedrooms, tmp_path):
    # Every study configuration is one the trainer accepts.
    for cfg in sorted((ROOT / "examples" / "study").glob("*.toml")):
        r = subprocess.run([str(BIN), "train", "--config", str(cfg), "--check"], capture_output=True, text=True)
        assert r.returncode == 0 and ": ok (" in r.stdout, (cfg, r.stderr)
    # A tiny run keeps snapshots; each is scored; `model curves` plots and tabulates them.
    cfg = config(tmp_path, bedrooms, name="st", steps=6, every=3)
    cfg.write_text(cfg.read_text().replace("ema_decay = 0.99", "ema_decay = 0.99\nsnapshots = [2, 6]"))
    run = tmp_path / "st"
    hierrel("train", "--config", cfg, "--out", run)
    for step in (2, 6):
        snap = run / "snapshots" / f"step-{step:07d}"
        assert json.loads((snap / "model.json").read_text())["step"] == step
        rooms = tmp_path / f"rooms{step}"
        hierrel("generate", "--model", snap, "--count", "3", "--steps", "5", "--guidance", "none", "--no-render",
                "--out", rooms)
        hierrel("eval", "--generated", rooms, "--reference", bedrooms, "--reference-split", "all",
                "--geometric-only", "--out", run / "eval" / f"step-{step:07d}" / "s1")
    out = tmp_path / "curves"
    r = hierrel("model", "curves", run, "--out", out)
    table = (out / "curves.md").read_text()
    assert "| st | 1 | 2 |" in table and "| st | 1 | 6 |" in table, table
    assert (out / "Col_obj_vs_hours.png").exists() and (out / "D_obj_vs_samples.png").exists()
    assert not (out / "FID_vs_hours.png").exists()  # geometric-only: no image metrics to plot
    bad = hierrel("model", "curves", tmp_path / "nowhere", "--out", out, check=False)
    assert bad.returncode == 1 and "nowhere" in bad.stderr and "config.toml" in bad.stderr, bad.stderr
    # A committed run state keeps its log gzipped (runs/): the same hours come out of it.
    import gzip
    import shutil
    saved = tmp_path / "saved" / "st"
    shutil.copytree(run / "eval", saved / "eval")
    shutil.copy(run / "config.toml", saved / "config.toml")
    (saved / "log.jsonl.gz").write_bytes(gzip.compress((run / "log.jsonl").read_bytes()))
    hierrel("model", "curves", saved, "--out", tmp_path / "curves-gz")
    assert (tmp_path / "curves-gz" / "curves.md").read_text() == table
    (saved / "log.jsonl.gz").unlink()
    nolog = hierrel("model", "curves", saved, "--out", tmp_path / "curves-gz", check=False)
    assert nolog.returncode == 1 and "no log.jsonl (or log.jsonl.gz)" in nolog.stderr, nolog.stderr


def test_results_table_means_over_seeds(tmp_path):
    # Folders differing only in -s<seed> become one row: the mean ± the spread (max - min).
    base = {"n_generated": 10, "backbone": "b", "kid_x1000": 1.0, "sca": 0.5, "ckl_x100": 0.1, "col_scene": 0.2,
            "r_out": None, "d_obj": 0.01, "facing_generated": 0.5,
            "wall": [{"class": "a", "generated": 0.5}, {"class": "b", "generated": 1.0},
                     {"class": "never generated", "generated": None}]}
    paths = []
    for seed, fid, col in [(1, 4.0, 0.3), (2, 6.0, 0.5)]:
        d = tmp_path / f"m-s{seed}"
        d.mkdir()
        (d / "metrics.json").write_text(json.dumps({**base, "fid": fid, "col_obj": col}))
        paths.append(str(d / "metrics.json"))
    p = subprocess.run([sys.executable, str(ROOT / "examples" / "results_table.py"), "--seeds", *paths],
                       capture_output=True, text=True, check=True)
    row = next(ln for ln in p.stdout.splitlines() if ln.startswith("| m |"))
    assert "| 2 | 5.00 ± 2.00 |" in row and "0.400 ± 0.200" in row and "0.750 ± 0.000" in row, row
    assert "| – |" in row  # R_out absent in every seed


def test_results_table_pairs_relative_change(tmp_path):
    # Seed groups two by two: triplet model against its baseline, marked * beyond twice
    # the larger seed spread; an odd number of groups is refused with the names.
    def write(name, seed, fid, col):
        d = tmp_path / f"{name}-s{seed}"
        d.mkdir()
        (d / "metrics.json").write_text(json.dumps({"n_generated": 10, "backbone": "b", "fid": fid, "sca": 0.5,
                                                    "col_obj": col, "col_scene": None, "r_out": None, "d_obj": 0.0}))
        return str(d / "metrics.json")
    paths = [write("t", 1, 9.0, 0.30), write("t", 2, 11.0, 0.32), write("b", 1, 10.0, 0.40), write("b", 2, 10.0, 0.42)]
    script = str(ROOT / "examples" / "results_table.py")
    p = subprocess.run([sys.executable, script, "--pairs", *paths], capture_output=True, text=True, check=True)
    row = next(ln for ln in p.stdout.splitlines() if ln.startswith("| t vs b |"))
    # FID: same mean, within the spread; Col_obj: -24 %, 0.10 apart against a spread of 0.02.
    assert "| 2 / 2 | +0 % | +0 % | -24 % * | – | – | – |" in row, row
    odd = subprocess.run([sys.executable, script, "--pairs", *paths[:2]], capture_output=True, text=True)
    assert odd.returncode != 0 and "1 seed groups (t)" in odd.stderr and "expected an even number" in odd.stderr, odd.stderr


def test_results_table_against_a_control_group(tmp_path):
    # --against NAME: every other seed group against the control group NAME, the same
    # relative change and * test as --pairs; an unknown control is refused by name.
    def write(name, seed, col):
        d = tmp_path / f"{name}-s{seed}"
        d.mkdir()
        (d / "metrics.json").write_text(json.dumps({"n_generated": 10, "backbone": "b", "fid": 10.0, "sca": 0.5,
                                                    "col_obj": col, "col_scene": None, "r_out": None, "d_obj": 0.0}))
        return str(d / "metrics.json")
    paths = [write("none", 1, 0.40), write("none", 2, 0.42), write("o2r", 1, 0.30), write("o2r", 2, 0.32),
             write("c2c", 1, 0.41), write("c2c", 2, 0.43)]
    script = str(ROOT / "examples" / "results_table.py")
    p = subprocess.run([sys.executable, script, "--against", "none", *paths], capture_output=True, text=True,
                       check=True)
    rows = [ln for ln in p.stdout.splitlines() if " vs none | 2 / 2 |" in ln]
    assert [r.split(" |")[0] for r in rows] == ["| o2r vs none", "| c2c vs none"], rows
    assert "| 2 / 2 | +0 % | +0 % | -24 % * |" in rows[0] and "| +2 % |" in rows[1], rows
    bad = subprocess.run([sys.executable, script, "--against", "all", *paths], capture_output=True, text=True)
    assert bad.returncode != 0 and "no seed group named 'all'" in bad.stderr and "none, o2r, c2c" in bad.stderr


def test_paired_check_compares_models_on_the_same_batches():
    # Two shipped models of one room scored on the same noised batches, every term on.
    script = str(ROOT / "examples" / "paired_check.sh")
    models = [str(ROOT / "assets" / "models" / m) for m in ("bedroom-uncond-baseline", "bedroom-uncond")]
    env = {**os.environ, "PAIRED_STEPS": "2", "HIERREL_BIN_OVERRIDE": str(BIN)}
    p = subprocess.run(["bash", script, *models], capture_output=True, text=True, env=env)
    assert p.returncode == 0, p.stderr
    rows = [ln for ln in p.stdout.splitlines() if ln.startswith("| bedroom-uncond")]
    assert len(rows) == 2 and "| 2 |" in rows[0] and "%" in rows[1] and "%" not in rows[0], p.stdout
    # The control's triplet terms are evaluated although it was trained without them.
    o2r = float(rows[0].split("|")[4])
    assert o2r > 0, rows[0]
    # The weights do not move: the two steps of one model see different batches, but a
    # rerun reproduces them exactly.
    again = subprocess.run(["bash", script, *models], capture_output=True, text=True, env=env)
    assert again.stdout == p.stdout
    wrong = subprocess.run(["bash", script, models[0], str(ROOT / "assets" / "models" / "livingroom-uncond")],
                           capture_output=True, text=True, env=env)
    assert wrong.returncode == 2 and "field 'data.room' is 'livingroom', expected 'bedroom'" in wrong.stderr
    usage = subprocess.run(["bash", script, models[0]], capture_output=True, text=True, env=env)
    assert usage.returncode == 2 and "usage" in usage.stderr


def test_results_table_usage_and_errors(tmp_path):
    script = [sys.executable, str(ROOT / "examples" / "results_table.py")]
    h = subprocess.run([*script, "--help"], capture_output=True, text=True)
    assert h.returncode == 0 and "--against NAME" in h.stdout
    assert subprocess.run(script, capture_output=True, text=True).returncode == 2
    bad = subprocess.run([*script, "--seed", "x"], capture_output=True, text=True)
    assert bad.returncode == 1 and "unknown option --seed" in bad.stderr
    gone = subprocess.run([*script, "--seeds", str(tmp_path / "m-s1" / "metrics.json")], capture_output=True, text=True)
    assert gone.returncode == 1 and "m-s1/metrics.json: no such metrics file" in gone.stderr


def test_wall_gaps_measures_the_back_edge_to_the_wall(tmp_path):
    # A 4 m square room; a tv_stand (half depth 0.25 m) with its back 2 cm from a wall in
    # the data, and generated ones 0.02, 0.2 and 0.6 m in front of theirs (one turned by
    # pi) and one with its back 0.1 m through the wall (signed: -0.1, behind it).
    square = {"polygons": [[[-2.0, -2.0], [2.0, -2.0], [2.0, 2.0], [-2.0, 2.0]]]}

    def obj(cls, z, yaw=0.0):
        return {"class": cls, "size": [0.6, 0.3, 0.25], "position": [0.0, 0.3, z], "yaw": yaw}
    ref = {"scenes": [{"floor": square, "split": "train",
                       "objects": [obj("tv_stand", -1.73), obj("armchair", 0.0), obj("tv_stand", 1.73, math.pi)]},
                      {"floor": square, "split": "test", "objects": [obj("tv_stand", 0.0)]}]}
    (tmp_path / "scenes.json").write_text(json.dumps(ref))
    gen = tmp_path / "gen"
    gen.mkdir()
    for i, (z, yaw) in enumerate([(1.73, math.pi), (-1.55, 0.0), (-1.15, 0.0), (-1.85, 0.0)]):
        (gen / f"r{i}.json").write_text(json.dumps({"floor": square, "objects": [obj("tv_stand", z, yaw)]}))
    script = str(ROOT / "examples" / "wall_gaps.py")
    p = subprocess.run([sys.executable, script, str(tmp_path / "scenes.json"), str(gen)], capture_output=True,
                       text=True, check=True)
    rows = {ln.split(" | ")[0]: ln for ln in p.stdout.splitlines() if ln.startswith("| /")}
    # The test-split room (a tv_stand mid-room) is not reference; the armchair is no wall class.
    # Columns: pieces, median, quartiles, behind the wall, against it, 10-40 cm in front.
    assert "| 2 | +0.020 | +0.020 to +0.020 | 0.000 | 1.000 | 0.000 |" in rows[f"| {tmp_path / 'scenes.json'}"], p.stdout
    assert "| 4 | +0.110 | -0.010 to +0.300 | 0.250 | 0.250 | 0.250 |" in rows[f"| {gen}"], p.stdout
    assert "wall classes: tv_stand" in p.stdout
    (tmp_path / "empty").mkdir()
    bad = subprocess.run([sys.executable, script, str(tmp_path / "scenes.json"), str(tmp_path / "empty")],
                         capture_output=True, text=True)
    assert bad.returncode != 0 and f"{tmp_path / 'empty'}: no room files" in bad.stderr, bad.stderr


def test_floor_exits_splits_straight_walls_from_notches(tmp_path):
    # An L of half-size 2 (the notch is x > 0, z > 0): a cabinet inside, one 0.1 m through
    # the outer wall at x = -2, one with a corner in the notch (on the bounding box).
    l_floor = {"polygons": [[[-2.0, -2.0], [2.0, -2.0], [2.0, 0.0], [0.0, 0.0], [0.0, 2.0], [-2.0, 2.0]]]}

    def obj(x, z):
        return {"class": "cabinet", "size": [0.5, 0.4, 0.3], "position": [x, 0.4, z], "yaw": 0.0}
    gen = tmp_path / "gen"
    gen.mkdir()
    room = {"floor": l_floor, "objects": [obj(-1.0, -1.0), obj(-1.6, 1.0), obj(0.8, -0.1)]}
    (gen / "r0.json").write_text(json.dumps(room))
    script = str(ROOT / "examples" / "floor_exits.py")
    p = subprocess.run([sys.executable, script, str(gen)], capture_output=True, text=True, check=True)
    assert "3 objects; off the floor 0.667: through a straight wall 0.333, in a notch only 0.333" in p.stdout, p.stdout
    assert "median 0.100" in p.stdout and "cabinet 2 of 3" in p.stdout, p.stdout
    (tmp_path / "empty").mkdir()
    bad = subprocess.run([sys.executable, script, str(tmp_path / "empty")], capture_output=True, text=True)
    assert bad.returncode != 0 and "no room files" in bad.stderr, bad.stderr
