"""Hostile and careless input (issue 16), as a user would meet it through the CLI and
the Python API: room ids that are paths, sets that would lose rooms."""

import json
import os
from pathlib import Path

import pytest

from conftest import ROOT
from test_model_cli import config

ESCAPES = ["../../escaped", "/tmp/hierrel-absolute-escape", "a/b", "..", "C:\\x", "CON"]


def nested(tmp_path):
    """A work folder two levels down, so that `../../x` from an output inside it still
    lands in tmp_path, where `escaped` sees it."""
    work = tmp_path / "a" / "b"
    work.mkdir(parents=True)
    return work


def escaped(tmp_path, work):
    """Everything written under tmp_path outside the work folder."""
    return sorted(p for p in tmp_path.rglob("*") if p not in (tmp_path / "a", work) and work not in p.parents)


def set_with_ids(src, ids):
    s = json.loads((Path(src) / "scenes.json").read_text())
    s["scenes"] = s["scenes"][: len(ids)]
    for room, i in zip(s["scenes"], ids):
        room["id"] = i
    return s


def test_room_ids_never_write_outside_out(hierrel, bedrooms, tmp_path):
    hierrel_py = pytest.importorskip("hierrel")
    root, tmp_path = tmp_path, nested(tmp_path)
    d = tmp_path / "set"
    d.mkdir()
    (d / "scenes.json").write_text(json.dumps(set_with_ids(bedrooms, ESCAPES)))
    stems = [hierrel_py.file_stem(i) for i in ESCAPES]
    assert len(set(stems)) == len(stems)
    hierrel("render", "topdown", d, "--out", tmp_path / "png")
    assert sorted(p.name for p in (tmp_path / "png").iterdir()) == sorted(f"{s}.png" for s in stems)
    hierrel("export", d, "--all", "--out", tmp_path / "glb", "--library", ROOT / "assets" / "library")
    assert sorted(p.name for p in (tmp_path / "glb").iterdir()) == sorted(f"{s}.glb" for s in stems)
    hierrel("data", "export-atiss", d, "--out", tmp_path / "atiss")
    back = hierrel_py.import_atiss(tmp_path / "atiss", "bedroom")[0]
    assert sorted(s.id for s in back) == sorted(ESCAPES), "the ids survive the folder names"
    assert not Path("/tmp/hierrel-absolute-escape.png").exists()
    assert escaped(root, tmp_path) == []


def test_generate_names_files_by_stem(hierrel, bedrooms, tmp_path):
    root, tmp_path = tmp_path, nested(tmp_path)
    cfg = config(tmp_path, bedrooms, steps=2, every=2)
    p = hierrel("train", "--config", cfg.write_text(cfg.read_text().replace('"tiny"', '"../x"')) and cfg,
                "--out", tmp_path / "bad", check=False)
    assert p.returncode == 1 and "field 'name'" in p.stderr
    hierrel("train", "--config", config(tmp_path, bedrooms, steps=2, every=2), "--out", tmp_path / "m")
    # A card someone else edited: its name becomes the rooms' ids.
    card = tmp_path / "m" / "checkpoint" / "model.json"
    card.write_text(card.read_text().replace('"name": "tiny"', '"name": "../../escape"'))
    hierrel("generate", "--model", tmp_path / "m" / "checkpoint", "--count", "2", "--guidance", "none", "--out", tmp_path / "g")
    names = sorted(p.name for p in (tmp_path / "g").iterdir())
    assert names == ["%2E%2E%2F%2E%2E%2Fescape_s0_0000.json", "%2E%2E%2F%2E%2E%2Fescape_s0_0000.png",
                     "%2E%2E%2F%2E%2E%2Fescape_s0_0001.json", "%2E%2E%2F%2E%2E%2Fescape_s0_0001.png", "sheet.png"]
    assert escaped(root, tmp_path) == []


def test_a_set_with_one_id_twice_is_refused_naming_both(hierrel, bedrooms, tmp_path):
    d = tmp_path / "dup"
    d.mkdir()
    (d / "scenes.json").write_text(json.dumps(set_with_ids(bedrooms, ["r1", "r2", "r1"])))
    for cmd in (["render", "topdown", d, "--out", tmp_path / "x"], ["data", "stats", d]):
        p = hierrel(*cmd, check=False)
        assert p.returncode == 1 and "scenes[2].id" in p.stderr and "scenes[0]" in p.stderr, p.stderr
    assert not (tmp_path / "x").exists()
    # Ids one file apart on Windows and macOS disks (letter case) are refused where files are written.
    (d / "scenes.json").write_text(json.dumps(set_with_ids(bedrooms, ["Bed", "bed"])))
    p = hierrel("render", "topdown", d, "--out", tmp_path / "y", check=False)
    assert p.returncode == 1 and "letter case" in p.stderr and "'Bed'" in p.stderr


def test_python_file_stem_is_the_addon_rule_and_save_scenes_checks_its_rooms(tmp_path):
    hierrel_py = pytest.importorskip("hierrel")
    import importlib.util

    spec = importlib.util.spec_from_file_location("names", ROOT / "blender_addon" / "names.py")
    names = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(names)
    ids = ESCAPES + ["", "%", "con", "%63on", "COM1", "com10", "é" * 200 + "a", "x" * 300, "a.b", "a_b", "room 7"]
    assert [names.file_stem(i) for i in ids] == [hierrel_py.file_stem(i) for i in ids]
    assert len({hierrel_py.file_stem(i) for i in ids}) == len(ids)
    rooms = hierrel_py.synthesize("bedroom", 3, seed=4)
    hierrel_py.save_scenes(tmp_path / "one.json", rooms)
    assert [r.id for r in hierrel_py.load_scenes(tmp_path / "one.json")] == [r.id for r in rooms]
    hierrel_py.save_scenes(tmp_path / "folder", rooms)
    assert (tmp_path / "folder" / "scenes.json").is_file()
    living = hierrel_py.synthesize("livingroom", 1, seed=4)
    with pytest.raises(ValueError, match=r"scenes\[3\].*livingroom"):
        hierrel_py.save_scenes(tmp_path / "mixed.json", rooms + living)
    with pytest.raises(hierrel_py.HierrelError, match=r"scenes\[3\]\.id"):
        hierrel_py.save_scenes(tmp_path / "dup.json", rooms + rooms[:1])
    assert not (tmp_path / "mixed.json").exists() and not (tmp_path / "dup.json").exists()


def test_nothing_replaces_a_data_set_or_earlier_rooms_unasked(hierrel, bedrooms, tmp_path):
    data = tmp_path / "data"
    hierrel("data", "synth", "--room", "bedroom", "--count", "5", "--seed", "3", "--out", data)
    before = (data / "scenes.json").read_bytes()
    empty = tmp_path / "no-rooms"
    (empty / "broken-room").mkdir(parents=True)
    (empty / "broken-room" / "boxes.npz").write_bytes(b"not a zip")
    p = hierrel("data", "import-atiss", empty, "--room", "bedroom", "--out", data, check=False)
    assert p.returncode == 1 and "kept no bedroom room" in p.stderr and "left as it was" in p.stderr, p.stderr
    p = hierrel("data", "synth", "--room", "bedroom", "--count", "0", "--out", data, check=False)
    assert p.returncode == 1 and "--count" in p.stderr
    assert (data / "scenes.json").read_bytes() == before
    # generate: a folder with an earlier run's rooms needs --overwrite, which replaces them all.
    cfg = config(tmp_path, bedrooms, steps=2, every=2)
    hierrel("train", "--config", cfg, "--out", tmp_path / "m")
    gen = ["generate", "--model", tmp_path / "m", "--guidance", "none", "--out", tmp_path / "g"]
    hierrel(*gen, "--count", "3")
    p = hierrel(*gen, "--count", "2", check=False)
    assert p.returncode == 1 and "holds 3 rooms" in p.stderr and "--overwrite" in p.stderr
    hierrel(*gen, "--count", "2", "--seed", "5", "--overwrite")
    assert sorted(f.name for f in (tmp_path / "g").glob("*.json")) == ["tiny_s5_0000.json", "tiny_s5_0001.json"]
    assert len(list((tmp_path / "g").glob("*.png"))) == 3  # two rooms and the sheet
    # A second command on a folder another one is writing fails at once.
    lock = tmp_path / "g" / ".hierrel.lock"
    lock.write_text(f"{os.getpid()} generate")
    p = hierrel(*gen, "--count", "1", "--overwrite", check=False)
    assert p.returncode == 1 and "another hierrel command" in p.stderr
    lock.unlink()
    # train: never into a folder of someone else's files.
    (tmp_path / "docs").mkdir()
    (tmp_path / "docs" / "thesis.tex").write_text("precious")
    p = hierrel("train", "--config", cfg, "--out", tmp_path / "docs", check=False)
    assert p.returncode == 1 and "is not a run folder" in p.stderr and "thesis.tex" in p.stderr
    assert sorted(f.name for f in (tmp_path / "docs").iterdir()) == ["thesis.tex"]


def test_python_generate_checks_its_numbers_and_overwrites_only_when_asked(hierrel, bedrooms, tmp_path):
    hierrel_py = pytest.importorskip("hierrel")
    for bad in (-1, 0, 2.5, True):
        with pytest.raises(ValueError, match="count"):
            hierrel_py.generate(room="bedroom", count=bad)
    cfg = config(tmp_path, bedrooms, steps=2, every=2)
    hierrel("train", "--config", cfg, "--out", tmp_path / "m")
    first = hierrel_py.generate(model=str(tmp_path / "m"), count=2, guidance="none", out=tmp_path / "g")
    with pytest.raises(hierrel_py.HierrelError, match="--overwrite"):
        hierrel_py.generate(model=str(tmp_path / "m"), count=1, guidance="none", out=tmp_path / "g")
    again = hierrel_py.generate(model=str(tmp_path / "m"), count=1, guidance="none", out=tmp_path / "g", overwrite=True)
    assert len(first) == 2 and len(again) == 1


def test_numbers_are_checked_before_they_are_used(hierrel, bedrooms, tmp_path):
    cfg = config(tmp_path, bedrooms, steps=2, every=2)
    hierrel("train", "--config", cfg, "--out", tmp_path / "m")
    gen = ["generate", "--model", tmp_path / "m", "--out", tmp_path / "g"]
    for flags, message in [
        (["--eta", "inf"], "--eta: expected 0 ≤ η ≤ 1"),
        (["--eta", "nan"], "--eta"),
        (["--count", "1000000000"], "--count: expected 1 to 1000000"),
        (["--count", "0"], "--count"),
        (["--batch", "100000000"], "--batch"),
        (["--steps", "0"], "--steps"),
        (["--collision-weight", "inf"], "collision_weight"),
        (["--guidance-clip=-1"], "clip"),
    ]:
        p = hierrel(*gen, *flags, check=False)
        assert p.returncode == 1 and message in p.stderr, (flags, p.stderr)
    assert not (tmp_path / "g").exists()
    p = hierrel("render", "topdown", bedrooms, "--size", "1000000", "--out", tmp_path / "r", check=False)
    assert p.returncode == 1 and "--size: expected 16 to 8192" in p.stderr
    # Configurations: a zero or huge size is named by train --check, before any tensor.
    base = cfg.read_text()
    bad = tmp_path / "bad.toml"
    for old, new, message in [
        ("heads = 2", "heads = 0", "model.denoiser.heads"),
        ("base = 16", "base = 1000000", "model.denoiser.base"),
        ("base = 16", "base = 15", "2 heads must divide"),
        ("batch = 8", "batch = 100000000", "train.batch"),
        ("diffusion_steps = 100", "diffusion_steps = 0", "model.diffusion_steps"),
    ]:
        assert old in base
        bad.write_text(base.replace(old, new))
        p = hierrel("train", "--config", bad, "--check", check=False)
        assert p.returncode == 1 and message in p.stderr, p.stderr
    # --check also reads what the run would read: the data set and the init_from model.
    # (An init_from folder a pipeline has not written yet is a warning; one that is not a model, an error.)
    (tmp_path / "notamodel").mkdir()
    for old, new, rc, message in [
        (f'dataset = "{bedrooms}"', 'dataset = "/nonexistent/rooms"', 1, "/nonexistent/rooms"),
        ("[train]", f'[train]\ninit_from = "{tmp_path / "notamodel"}"', 1, "train.init_from"),
        ("[train]", '[train]\ninit_from = "/nonexistent/model"', 0, "warning: train.init_from"),
    ]:
        assert old in base
        bad.write_text(base.replace(old, new))
        p = hierrel("train", "--config", bad, "--check", check=False)
        assert p.returncode == rc and message in p.stderr, p.stderr
    # Positions and sizes out of any room: refused where they are read, once each.
    s = json.loads((Path(bedrooms) / "scenes.json").read_text())
    room = s["scenes"][0]
    for field, value, message in [("position", 1e20, "within ±100 m"), ("size", 1e19, "half-extents from 0.0005 to 10 m")]:
        r = json.loads(json.dumps(room))
        r["objects"][0][field][0] = value
        f = tmp_path / f"{field}.json"
        f.write_text(json.dumps({"format": "hierrel.scene", "version": 1, **r}))
        for cmd in (["render", "topdown", f, "--out", tmp_path / "x.png"], [*gen, "--objects", f]):
            p = hierrel(*cmd, check=False)
            assert p.returncode == 1 and p.stderr.count(message) == 1, p.stderr
            assert p.stderr.count(f"objects[0].{field}") == 1, p.stderr


def test_python_render_refuses_sizes_it_cannot_allocate():
    hierrel_py = pytest.importorskip("hierrel")
    s = hierrel_py.synthesize("bedroom", 1)[0]
    with pytest.raises(ValueError, match="size: expected 16 to 8192"):
        s.render(size=10**6)
    assert s.render(size=64).shape == (64, 64, 3)


def test_triplets_refuse_rooms_no_data_set_holds_at_once(hierrel, bedrooms, tmp_path):
    s = json.loads((Path(bedrooms) / "scenes.json").read_text())
    room = s["scenes"][0]
    # 1000 small objects on a grid: a room no room type holds.
    obj = room["objects"][0]
    room["objects"] = [{**obj, "class": "nightstand", "size": [0.1, 0.2, 0.1],
                        "position": [-2.0 + 0.13 * (i % 32), 0.2, -2.0 + 0.13 * (i // 32)]} for i in range(1000)]
    s["scenes"] = [room]
    d = tmp_path / "big"
    d.mkdir()
    (d / "scenes.json").write_text(json.dumps(s))
    for cmd in (["triplets", d / "scenes.json", "--out", tmp_path / "t.png"], ["triplets", "extract", d],
                ["triplets", "stats", d]):
        p = hierrel(*cmd, check=False)
        assert p.returncode == 1 and "1000 objects" in p.stderr and "at most 256" in p.stderr, p.stderr
    hierrel_py = pytest.importorskip("hierrel")
    big = hierrel_py.load_scenes(d)[0]
    with pytest.raises(ValueError, match="at most 256"):
        hierrel_py.extract_triplets(big)
    with pytest.raises(ValueError, match="eps"):
        hierrel_py.extract_triplets(hierrel_py.load_scenes(bedrooms)[0], eps=float("nan"))


def test_cards_must_agree_with_their_weights_and_have_sane_bounds(hierrel, bedrooms, tmp_path):
    cfg = config(tmp_path, bedrooms, steps=2, every=2)
    hierrel("train", "--config", cfg, "--out", tmp_path / "m")
    card = tmp_path / "m" / "checkpoint" / "model.json"
    good = json.loads(card.read_text())
    for edit, message in [
        (lambda c: c.update(slots=3), "fields 'slots'/'dim'"),
        (lambda c: c["bounds"].update(translations=[1.0, 0.0, 1.0, -1.0, 0.0, -1.0]), "bounds.translations"),
        (lambda c: c["model"]["denoiser"].update(heads=0), "model.denoiser.heads"),
    ]:
        c = json.loads(json.dumps(good))
        edit(c)
        card.write_text(json.dumps(c))
        p = hierrel("generate", "--model", tmp_path / "m", "--guidance", "none", "--out", tmp_path / "g", check=False)
        assert p.returncode == 1 and message in p.stderr and "model.json" in p.stderr, p.stderr
    assert not (tmp_path / "g").exists()


def test_weights_files_that_lie_about_their_tensors_are_refused(hierrel, bedrooms, tmp_path):
    """The safetensors header is checked before libtorch reads a file: a truncated
    file, a header length past the end, a non-float weight, offsets that overlap."""
    cfg = config(tmp_path, bedrooms, steps=2, every=2)
    hierrel("train", "--config", cfg, "--out", tmp_path / "m")
    ckpt = tmp_path / "m" / "checkpoint"
    weights = ckpt / "model.safetensors"
    good = weights.read_bytes()
    n = int.from_bytes(good[:8], "little")
    header = json.loads(good[8 : 8 + n])
    name = next(k for k in sorted(header) if k != "__metadata__" and header[k]["dtype"] == "F32")

    def with_header(h):
        text = json.dumps(h).encode()
        return len(text).to_bytes(8, "little") + text + good[8 + n :]

    lying_dtype = json.loads(json.dumps(header))
    lying_dtype[name]["dtype"] = "I32"
    overlap = json.loads(json.dumps(header))
    b, e = overlap[name]["data_offsets"]
    overlap[name]["data_offsets"] = [b + 4, e + 4] if b else [4, e + 4]
    for data, message in [
        (good[: len(good) // 2], "truncated"),
        ((10**9).to_bytes(8, "little") + good[8:], "header length"),
        (with_header(lying_dtype), f"tensor '{name}' field 'dtype'"),
        (with_header(overlap), "data_offsets"),
    ]:
        weights.write_bytes(data)
        p = hierrel("generate", "--model", tmp_path / "m", "--guidance", "none", "--out", tmp_path / "g", check=False)
        assert p.returncode == 1 and message in p.stderr and "model.safetensors" in p.stderr, p.stderr
    assert not (tmp_path / "g").exists()
    # A resumed run reads its optimiser state the same way.
    weights.write_bytes(good)
    opt = ckpt / "optimizer.safetensors"
    opt.write_bytes(opt.read_bytes()[:100])
    p = hierrel("train", "--config", cfg, "--out", tmp_path / "m", "--resume", check=False)
    assert p.returncode == 1 and "optimizer.safetensors" in p.stderr, p.stderr
