"""The pipeline's outputs pinned: generated data, triplets and renders byte for byte,
a 50-step training run's losses and a shipped model's rooms to float tolerance
(libtorch picks its CPU kernels by instruction set, so the last bits of a float
may differ between machines; the pure-Rust stages do not).

A refactor must leave every value here unchanged. A change that is meant to alter
an output re-records it: `HIERREL_BLESS=1 pytest tests/test_pipeline_outputs.py`,
and the diff of tests/golden/pipeline.json shows what moved.
"""

import hashlib
import json
import os
from pathlib import Path

import pytest

from conftest import ROOT

GOLDEN = ROOT / "tests" / "golden" / "pipeline.json"
BLESS = os.environ.get("HIERREL_BLESS") == "1"

TRAIN = """
name = "golden"
[data]
room = "bedroom"
synth_count = 24
synth_seed = 5
[model]
diffusion_steps = 100
diffuse_features = false
[model.denoiser]
part_dim = 16
base = 16
mults = [1]
blocks = 1
heads = 2
embed = 16
groups = 4
[train]
steps = 50
batch = 8
lr = 1e-3
checkpoint_every = 25
threads = 1
ema_decay = 0.99
[losses]
o2r = 0.025
o2o = 0.05
c2c = 0.04
iou = "exact"
collision = 0.5
"""


def sha(path):
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def room_numbers(d):
    """Every generated object's class and numbers, room by room."""
    out = []
    for p in sorted(Path(d).glob("*.json")):
        if p.name == "settle.json":
            continue
        s = json.loads(p.read_text())
        out.append([[o["class"], *o["position"], *o["size"], o["yaw"]] for o in s["objects"]])
    return out


@pytest.fixture(scope="module")
def outputs(hierrel, tmp_path_factory):
    d = tmp_path_factory.mktemp("pipeline")
    got = {"bytes": {}, "floats": {}}
    b = got["bytes"]
    for room, n, seed in [("bedroom", 30, 7), ("livingroom", 12, 3), ("diningroom", 12, 9)]:
        data = d / room
        hierrel("data", "synth", "--room", room, "--count", n, "--seed", seed, "--out", data)
        b[f"data {room}"] = sha(data / "scenes.json")
        hierrel("triplets", "extract", data)
        b[f"triplets {room}"] = sha(data / "triplets.json")
        png = d / f"{room}-triplets.png"
        hierrel("triplets", data, "--index", 1, "--out", png)
        b[f"triplet drawing {room}"] = sha(png)
        for style in ["fid", "view"]:
            r = d / f"{room}-{style}"
            hierrel("render", "topdown", data, "--style", style, "--limit", 4, "--out", r, "--sheet", d / f"{room}-{style}-sheet.png")
            for i, p in enumerate(sorted(r.glob("*.png"))):
                b[f"render {room} {style} {i}"] = sha(p)
            b[f"sheet {room} {style}"] = sha(d / f"{room}-{style}-sheet.png")
    hierrel("data", "synth", "--room", "bedroom", "--count", 8, "--seed", 2, "--features", "zero", "--out", d / "zero")
    b["data bedroom zero features"] = sha(d / "zero" / "scenes.json")

    cfg = d / "golden.toml"
    cfg.write_text(TRAIN)
    hierrel("train", "--config", cfg, "--out", d / "run")
    log = [json.loads(ln) for ln in (d / "run" / "log.jsonl").read_text().splitlines() if ln.strip()]
    keys = ["loss", "diffusion", "o2r", "o2o", "c2c", "collision"]
    got["floats"]["train losses"] = [[r[k] for k in keys] for r in log]

    model = ROOT / "assets" / "models" / "bedroom-uncond"
    for guidance in ["none", "all"]:
        out = d / f"gen-{guidance}"
        args = ["--guidance", guidance]
        hierrel("generate", "--model", model, "--count", 3, "--seed", 4, "--no-render", "--out", out, *args)
        got["floats"][f"generate bedroom-uncond {guidance}"] = room_numbers(out)
    return got


def close(a, b, rel=2e-3, abs_=2e-4):
    if isinstance(a, list):
        return isinstance(b, list) and len(a) == len(b) and all(close(x, y, rel, abs_) for x, y in zip(a, b))
    if isinstance(a, str):
        return a == b
    return abs(a - b) <= abs_ + rel * abs(b)


def test_outputs_match_the_recorded_ones(outputs):
    if BLESS:
        GOLDEN.parent.mkdir(exist_ok=True)
        GOLDEN.write_text(json.dumps(outputs, indent=1) + "\n")
        pytest.skip(f"re-recorded {GOLDEN}")
    want = json.loads(GOLDEN.read_text())
    changed = [k for k in want["bytes"] if outputs["bytes"].get(k) != want["bytes"][k]]
    assert sorted(outputs["bytes"]) == sorted(want["bytes"]), "the set of pinned outputs changed"
    assert not changed, f"outputs that are no longer byte-identical: {changed}"
    for k, v in want["floats"].items():
        assert close(outputs["floats"][k], v), f"{k}: differs beyond float tolerance"


def test_the_comparison_fails_on_a_real_change(outputs):
    # The tolerance must not hide a change a refactor could make: a loss off by 1 %.
    losses = outputs["floats"]["train losses"]
    bumped = [[x * 1.01 for x in row] for row in losses]
    assert close(losses, losses) and not close(bumped, losses)
