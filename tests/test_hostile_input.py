"""Hostile and careless input (issue 16), as a user would meet it through the CLI and
the Python API: room ids that are paths, sets that would lose rooms."""

import json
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
