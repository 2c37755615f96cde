"""The generation request (issue 18): one contract for the CLI flags, request files,
and (through its JSON Schema) the Python package and the Blender add-on."""

import json

from conftest import ROOT

SCHEMA = ROOT / "docs" / "schema" / "request.schema.json"


def test_the_checked_in_schema_is_what_the_engine_writes(hierrel, tmp_path):
    printed = hierrel("schema", "request").stdout
    assert printed == SCHEMA.read_text(), "docs/schema/request.schema.json is stale: run `hierrel schema request --out docs/schema/request.schema.json`"
    hierrel("schema", "request", "--out", tmp_path / "s.json")
    schema = json.loads((tmp_path / "s.json").read_text())
    props = schema["properties"]
    assert props["steps"]["default"] == 50 and props["eta"]["default"] == 1.0 and props["count"]["minimum"] == 1
    assert schema["additionalProperties"] is False


def test_a_request_file_and_the_flags_make_the_same_rooms(hierrel, tmp_path):
    hierrel("generate", "--room", "bedroom", "--count", "3", "--seed", "5", "--steps", "10",
            "--guidance", "collision", "--no-render", "--out", tmp_path / "flags")
    req = tmp_path / "req.json"
    req.write_text(json.dumps({"room": "bedroom", "count": 3, "seed": 5, "steps": 10,
                               "guidance": {"mode": "collision"}, "render": False, "out": str(tmp_path / "file")}))
    hierrel("generate", "--request", req)
    flags = sorted(p.name for p in (tmp_path / "flags").iterdir())
    assert flags == sorted(p.name for p in (tmp_path / "file").iterdir()) and len(flags) == 4
    for name in flags:
        assert (tmp_path / "flags" / name).read_bytes() == (tmp_path / "file" / name).read_bytes(), name
    # Flags beside the file override its fields; the defaults are the schema's.
    p = hierrel("generate", "--request", req, "--count", "1", "--steps", "50", "--out", tmp_path / "over")
    assert "1 bedroom rooms" in p.stdout and "DDIM-50 (η 1)" in p.stdout, p.stdout
    assert len(list((tmp_path / "over").glob("*.json"))) == 2  # the room and settle.json


def test_bad_requests_name_the_file_and_the_field(hierrel, bedrooms, tmp_path):
    given = json.loads((bedrooms / "scenes.json").read_text())["scenes"][0]["objects"]
    for body, message in [
        ({"room": "bedroom", "count": 0}, "count: expected 1 to"),
        ({"room": "bedroom", "colour": 1}, "field 'colour'"),
        ({"room": "bedroom", "sampler": "euler"}, "field 'sampler'"),
        ({"room": "bedroom", "task": "complete"}, "objects: task 'complete'"),
        ({"room": "bedroom", "objects": given}, "an unconditional request takes no given objects"),
        ({"room": "livingroom", "task": "rearrange", "objects": given, "model": "bedroom-uncond"}, "objects[0].class"),
        ({"room": "bedroom", "floors": [{"floor": {"polygons": [[[0, 0], [1, 0]]]}}]}, "floors[0].floor.polygons[0]"),
        ({"model": "bedroom-uncond", "room": "diningroom"}, "generates bedroom"),
        ({"format": "hierrel.scene", "room": "bedroom"}, "'format'/'version'"),
        ({"room": "bedroom", "guidance": {"clip_m": 0}}, "guidance.clip_m"),
    ]:
        req = tmp_path / "bad.json"
        req.write_text(json.dumps({**body, "out": str(tmp_path / "g")}))
        p = hierrel("generate", "--request", req, check=False)
        assert p.returncode == 1 and message in p.stderr and "bad.json" in p.stderr, (body, p.stderr)
    p = hierrel("generate", "--room", "bedroom", check=False)
    assert p.returncode == 1 and "--out: expected an output folder" in p.stderr, p.stderr
    assert not (tmp_path / "g").exists()


def test_python_generate_sends_a_request_with_only_what_it_was_given(bedrooms, tmp_path):
    import pytest

    hierrel_py = pytest.importorskip("hierrel")
    # No default is repeated in Python: an argument left out is the engine's.
    rooms = hierrel_py.generate(room="bedroom", guidance="none", out=tmp_path / "g")
    assert len(rooms) == 1 and rooms[0].id.endswith("_s0_0000"), rooms[0].id
    src = hierrel_py.load_scenes(bedrooms)[0]
    with pytest.raises(hierrel_py.HierrelError, match="the scene is a bedroom, the request is for livingroom"):
        hierrel_py.generate(room="livingroom", rearrange=src)
    with pytest.raises(hierrel_py.HierrelError, match="eta"):
        hierrel_py.generate(room="bedroom", eta=3.0)
