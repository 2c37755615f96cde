"""`hierrel serve`, the persistent engine (docs/serve.md), driven directly as JSON
lines and through the one Python client, `hierrel/engine.py`: many requests on one
loaded model, bad lines answered with errors while serving goes on, rooms equal to
what `hierrel generate --request` writes, export, the life cycle (shutdown, end of
input, SIGTERM/SIGINT idle and mid-request), and the client's restarts, timeouts and
errors; the one binary finder's order."""

import importlib.util
import json
import os
import queue
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from conftest import BIN, ROOT

ENGINE_PY = ROOT / "rust" / "hierrel-py" / "python" / "hierrel" / "engine.py"
ANSWER_TIMEOUT = 300.0
# A request long enough to be interrupted (many batches, so progress comes first).
LONG = {"model": "bedroom-uncond", "count": 128, "batch": 8, "steps": 50, "seed": 1}


def load_engine_module(path=ENGINE_PY, name="hierrel_engine_under_test"):
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    return mod


engine = load_engine_module()


@pytest.fixture(scope="module", autouse=True)
def built():
    if not BIN.exists():
        pytest.fail(f"{BIN} is missing: run `make build` first (make test does)")


def clean_env():
    # The binary must find libtorch by itself (rpath).
    return {"PATH": "/usr/bin:/bin", "HOME": os.environ.get("HOME", "/root")}


class Serve:
    """One `hierrel serve` driven by hand: raw lines in, parsed answers out."""

    def __init__(self, *args, cwd=None):
        self.p = subprocess.Popen([str(BIN), "serve", *args], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                  stderr=subprocess.PIPE, env=clean_env(), cwd=cwd)
        self.answers: queue.Queue = queue.Queue()
        self.stderr: list[bytes] = []
        threading.Thread(target=self._read, daemon=True).start()
        threading.Thread(target=lambda: self.stderr.extend(self.p.stderr), daemon=True).start()

    def _read(self):
        for line in self.p.stdout:
            self.answers.put(json.loads(line))
        self.answers.put(None)

    def send(self, msg):
        line = msg if isinstance(msg, (str, bytes)) else json.dumps(msg)
        line = line.encode() if isinstance(line, str) else line
        self.p.stdin.write(line.rstrip(b"\n") + b"\n")
        self.p.stdin.flush()

    def answer(self, timeout=ANSWER_TIMEOUT):
        a = self.answers.get(timeout=timeout)
        assert a is not None, "the engine closed its output: " + b"".join(self.stderr).decode(errors="replace")
        return a

    def final(self, timeout=ANSWER_TIMEOUT):
        """The progress answers and then the result or error of the next message."""
        progress = []
        while True:
            a = self.answer(timeout)
            if a["type"] == "progress":
                progress.append(a)
                continue
            return progress, a

    def ask(self, msg, timeout=ANSWER_TIMEOUT):
        self.send(msg)
        return self.final(timeout)[1]

    def wait(self, timeout=60):
        return self.p.wait(timeout=timeout)

    def close(self):
        if self.p.poll() is None:
            self.p.kill()
            self.p.wait()


@pytest.fixture
def serve():
    made = []

    def start(*args, **kw):
        s = Serve(*args, **kw)
        made.append(s)
        return s

    yield start
    for s in made:
        s.close()


def generate_files(hierrel, tmp_path, request, name):
    """What `hierrel generate --request` writes for `request`: {file name: parsed}."""
    out = tmp_path / name
    req = tmp_path / f"{name}.json"
    req.write_text(json.dumps({**request, "out": str(out), "render": False}))
    hierrel("generate", "--request", req)
    return {p.name: json.loads(p.read_text()) for p in sorted(out.iterdir())}, out


def test_many_requests_on_one_loaded_model(serve):
    s = serve()
    v = s.ask({"id": "v", "op": "version"})
    assert v["type"] == "result" and v["id"] == "v" and v["protocol"] == 1 and v["version"]
    for seed in range(6):
        s.send({"id": seed, "op": "generate",
                "request": {"model": "bedroom-uncond", "count": 2, "seed": seed, "steps": 10}})
        progress, r = s.final()
        assert r["type"] == "result" and r["id"] == seed, r
        assert [d["id"] for d in r["rooms"]] == [f"bedroom-uncond_s{seed}_{i:04d}" for i in range(2)]
        assert all(d["format"] == "hierrel.scene" and d["room_type"] == "bedroom" for d in r["rooms"])
        assert r["settle"] is not None and r["seconds"] >= 0 and "out" not in r
        assert all(p["id"] == seed and p["total"] == 2 and 0 <= p["done"] <= 2 for p in progress)
    assert s.p.poll() is None  # one process served every request
    r = s.ask({"id": 99, "op": "shutdown"})
    assert r == {"id": 99, "type": "result"} or (r["type"] == "result" and r["id"] == 99)
    assert s.wait() == 0


def test_bad_lines_get_an_error_and_serving_goes_on(serve):
    s = serve()
    bad = [
        ("this is not json", None, "JSON"),
        ("[1, 2]", None, "object"),
        ('"text"', None, "object"),
        (json.dumps({"id": 1, "op": "generate", "colour": 1, "request": {"room": "bedroom"}}), 1, "colour"),
        (json.dumps({"id": 2, "op": "generate", "request": {"room": "bedroom", "colour": 1}}), 2, "colour"),
        (json.dumps({"id": 3, "op": "fly"}), 3, "fly"),
        (json.dumps({"id": 4, "op": "generate"}), 4, "request"),
        (json.dumps({"id": 5, "op": "generate", "request": {"room": "kitchen"}}), 5, "room"),
        (json.dumps({"id": 6, "op": "export", "rooms": []}), 6, "out"),
        (json.dumps({"id": [7], "op": "generate", "request": {"room": "bedroom", "count": 0}}), [7], "count"),
    ]
    for i, (line, want_id, needle) in enumerate(bad):
        s.send(line)
        s.send("")  # a blank line is no message and gets no answer
        a = s.answer()
        assert a["type"] == "error" and a["id"] == want_id and needle in a["message"], (line, a)
        # The engine keeps serving: a good request between the bad ones works.
        if i % 3 == 2:
            r = s.ask({"id": f"good{i}", "op": "generate", "request": {"room": "bedroom", "steps": 5}})
            assert r["type"] == "result" and r["id"] == f"good{i}" and len(r["rooms"]) == 1, r
    assert s.ask({"id": "v", "op": "version"})["type"] == "result"
    s.p.stdin.close()  # end of input: exit 0
    assert s.wait() == 0


def test_served_rooms_are_the_files_of_generate_request(hierrel, serve, tmp_path):
    request = {"model": "bedroom-uncond", "count": 3, "seed": 7, "steps": 10}
    files, _ = generate_files(hierrel, tmp_path, request, "cli")
    s = serve()
    r = s.ask({"id": 1, "op": "generate", "request": request})
    assert r["type"] == "result", r
    served = {f"{d['id']}.json": d for d in r["rooms"]}
    settle = files.pop("settle.json")
    assert sorted(served) == sorted(files)
    for name, doc in files.items():
        # The same documents (the file is pretty-printed JSON of the same values).
        assert json.dumps(served[name], sort_keys=True) == json.dumps(doc, sort_keys=True), name
    assert r["settle"] == settle
    # With `out`, the engine writes exactly the files `hierrel generate` writes.
    out = tmp_path / "served"
    r = s.ask({"id": 2, "op": "generate", "request": {**request, "out": str(out), "render": False}})
    assert r["type"] == "result" and r["out"] == str(out), r
    cli = tmp_path / "cli"
    assert sorted(p.name for p in out.iterdir()) == sorted(p.name for p in cli.iterdir())
    for p in cli.iterdir():
        assert (out / p.name).read_bytes() == p.read_bytes(), p.name
    # A folder holding rooms is refused unless overwrite, as the command refuses it.
    r = s.ask({"id": 3, "op": "generate", "request": {**request, "out": str(out), "render": False}})
    assert r["type"] == "error" and "overwrite" in r["message"], r
    # Guidance off: raw samples, no settle report.
    r = s.ask({"id": 4, "op": "generate", "request": {**request, "guidance": {"mode": "none"}}})
    assert r["type"] == "result" and r["settle"] is None


def test_export_writes_glb_files(serve, tmp_path):
    s = serve()
    r = s.ask({"id": 1, "op": "generate", "request": {"room": "livingroom", "count": 2, "steps": 5}})
    rooms = r["rooms"]
    out = tmp_path / "glb"
    e = s.ask({"id": 2, "op": "export", "rooms": rooms, "out": str(out)})
    assert e["type"] == "result" and e["id"] == 2, e
    assert [Path(f) for f in e["files"]] == [out / f"{d['id']}.glb" for d in rooms]
    for f in e["files"]:
        assert Path(f).read_bytes()[:4] == b"glTF"
    lib = s.ask({"id": 3, "op": "export", "rooms": rooms[:1], "out": str(tmp_path / "lib"),
                 "library": str(ROOT / "assets" / "library"), "retrieval": "size"})
    assert lib["type"] == "result" and len(lib["files"]) == 1, lib
    bad = s.ask({"id": 4, "op": "export", "rooms": [{"id": "x"}], "out": str(tmp_path / "bad")})
    assert bad["type"] == "error" and "rooms[0]" in bad["message"], bad
    bad = s.ask({"id": 5, "op": "export", "rooms": rooms, "out": str(tmp_path / "x"), "retrieval": "colour"})
    assert bad["type"] == "error" and "retrieval" in bad["message"], bad


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_a_signal_while_idle_exits_0(serve, sig):
    s = serve()
    assert s.ask({"id": 1, "op": "version"})["type"] == "result"
    s.p.send_signal(sig)
    assert s.wait() == 0


def test_sigterm_mid_request_delivers_the_result_then_exits_0(serve):
    s = serve()
    s.send({"id": "long", "op": "generate", "request": LONG})
    first = s.answer()
    assert first["type"] == "progress" and first["done"] < first["total"], first
    s.p.send_signal(signal.SIGTERM)
    _, r = s.final()
    assert r["type"] == "result" and r["id"] == "long" and len(r["rooms"]) == LONG["count"]
    assert s.wait() == 0


def test_a_model_of_another_room_type_is_refused(hierrel, serve, tmp_path):
    request = {"model": "bedroom-uncond", "room": "livingroom"}
    s = serve()
    r = s.ask({"id": 1, "op": "generate", "request": request})
    assert r["type"] == "error" and "generates bedroom" in r["message"], r
    # The command's wording: `hierrel generate --request` says the same after its file name.
    req = tmp_path / "req.json"
    req.write_text(json.dumps({**request, "out": str(tmp_path / "g")}))
    cli = hierrel("generate", "--request", req, check=False)
    assert cli.returncode == 1
    message = r["message"].removeprefix("request: ")
    assert message in cli.stderr, (r["message"], cli.stderr)
    # Through the client the message is unchanged.
    with engine.Engine(binary=BIN) as e:
        with pytest.raises(engine.EngineError) as err:
            e.generate(request)
        assert str(err.value) == r["message"]


def test_floors_too_small_or_too_large_are_refused_naming_the_size(serve):
    s = serve()
    square = lambda h: {"floor": {"polygons": [[[-h, -h], [h, -h], [h, h], [-h, h]]]}}  # noqa: E731
    r = s.ask({"id": 1, "op": "generate", "request": {"model": "bedroom-floor", "floors": [square(0.1)]}})
    assert r["type"] == "error" and "0.20 × 0.20 m" in r["message"] and "floors[0]" in r["message"], r
    r = s.ask({"id": 2, "op": "generate", "request": {"model": "bedroom-floor", "floors": [square(10.0)]}})
    assert r["type"] == "error" and "20.00 × 20.00 m" in r["message"], r
    r = s.ask({"id": 3, "op": "generate", "request": {"model": "bedroom-floor", "floors": [square(2.0)], "steps": 5}})
    assert r["type"] == "result" and r["rooms"][0]["floor"] == square(2.0)["floor"], r


# The client ---------------------------------------------------------------------


def test_engine_client_requests_progress_and_restarts_after_kill_9():
    calls = []
    with engine.Engine(binary=BIN) as e:
        assert e.pid is None  # started lazily
        v = e.version()
        assert v["protocol"] == engine.PROTOCOL and v["version"]
        pid = e.pid
        r = e.generate({"model": "bedroom-uncond", "count": 4, "batch": 2, "steps": 5},
                       on_progress=lambda d, t: calls.append((d, t)))
        assert len(r["rooms"]) == 4 and e.pid == pid
        assert calls and all(t == 4 for _, t in calls) and calls[-1][0] <= 4
        # Non-blocking: submit + poll.
        h = e.submit({"op": "generate", "request": {"model": "bedroom-uncond", "count": 2, "steps": 5}})
        first = e.poll(h)
        while (res := e.poll(h, wait=0.1)) is None:
            pass
        assert first is None and h.done and len(res["rooms"]) == 2 and e.poll(h) is res
        # kill -9 while idle: the next request starts a new engine.
        os.kill(pid, signal.SIGKILL)
        time.sleep(0.2)
        assert len(e.generate({"room": "bedroom", "steps": 5})["rooms"]) == 1
        assert e.pid not in (None, pid)
        # kill -9 mid-request: a clear error naming the signal, then a new engine.
        pid = e.pid
        h = e.submit({"op": "generate", "request": LONG})
        while h.progress is None:
            assert e.poll(h, wait=0.1) is None
        os.kill(pid, signal.SIGKILL)
        with pytest.raises(engine.EngineError, match="killed by signal 9"):
            while e.poll(h, wait=0.1) is None:
                pass
        assert len(e.generate({"room": "bedroom", "steps": 5})["rooms"]) == 1 and e.pid != pid
        # An error answer keeps the engine.
        pid = e.pid
        with pytest.raises(engine.EngineError, match="count"):
            e.generate({"room": "bedroom", "count": 0})
        assert e.pid == pid
    assert e.pid is None


def test_a_timeout_raises_stops_the_engine_and_the_next_request_works(tmp_path):
    e = engine.Engine(binary=BIN)
    try:
        e.version()
        pid = e.pid
        t0 = time.monotonic()
        with pytest.raises(engine.EngineError, match="did not answer 'generate' within 0.5 s"):
            e.request({"op": "generate", "request": LONG}, timeout=0.5)
        assert time.monotonic() - t0 < 15
        assert e.pid is None
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)
        assert len(e.generate({"room": "bedroom", "steps": 5})["rooms"]) == 1
        exported = e.export(e.generate({"room": "bedroom", "steps": 5})["rooms"], tmp_path / "glb")
        assert len(exported) == 1 and exported[0].read_bytes()[:4] == b"glTF"
    finally:
        assert e.close() == 0  # shutdown, exit status 0


def fake_engine(tmp_path, body):
    p = tmp_path / "fake-hierrel"
    p.write_text(f"#!{sys.executable}\nimport json, sys\n{body}\n")
    p.chmod(0o755)
    return p


def test_an_engine_that_dies_is_an_error_with_its_stderr(tmp_path):
    fake = fake_engine(tmp_path, "sys.stdin.readline()\nsys.stderr.write('boom: out of memory\\n')\nsys.exit(3)")
    e = engine.Engine(binary=fake)
    with pytest.raises(engine.EngineError) as err:
        e.version()
    assert "exited with status 3" in str(err.value) and "boom: out of memory" in str(err.value)
    # A binary that cannot start at all.
    with pytest.raises(engine.EngineError, match="could not start"):
        engine.Engine(binary=tmp_path / "nowhere").version()
    e.close()


def make_exe(p: Path) -> Path:
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text("#!/bin/sh\nexit 0\n")
    p.chmod(0o755)
    return p


def test_find_binary_order(tmp_path, monkeypatch):
    # A copy of engine.py inside an installed-package layout inside a source tree.
    pkg = tmp_path / "tree" / "python" / "hierrel"
    pkg.mkdir(parents=True)
    shutil.copy(ENGINE_PY, pkg / "engine.py")
    mod = load_engine_module(pkg / "engine.py", "hierrel_engine_order")
    pref = make_exe(tmp_path / "pref" / "hierrel")
    env = make_exe(tmp_path / "env" / "hierrel")
    bundled = make_exe(pkg / "bin" / "hierrel")
    tree = make_exe(tmp_path / "tree" / "target" / "release" / "hierrel")
    on_path = make_exe(tmp_path / "path" / "hierrel")
    monkeypatch.setenv("HIERREL_BIN", str(env))
    monkeypatch.setenv("PATH", str(on_path.parent))
    assert mod.find_binary(str(pref)) == pref
    assert mod.find_binary() == env
    monkeypatch.delenv("HIERREL_BIN")
    assert mod.find_binary() == bundled
    bundled.unlink()
    assert mod.find_binary() == tree
    tree.unlink()
    assert mod.find_binary() == on_path
    on_path.unlink()
    with pytest.raises(mod.EngineError) as err:
        mod.find_binary()
    msg = str(err.value)
    for what in ("$HIERREL_BIN (not set)", str(pkg / "bin" / "hierrel"), "source tree", "PATH"):
        assert what in msg, msg
    # A preference or $HIERREL_BIN that is set but wrong is an error, not skipped.
    make_exe(on_path)
    with pytest.raises(mod.EngineError, match="not found or not executable: /nonexistent/hierrel"):
        mod.find_binary("/nonexistent/hierrel")
    monkeypatch.setenv("HIERREL_BIN", str(tmp_path / "pref"))  # a folder
    with pytest.raises(mod.EngineError, match=r"\$HIERREL_BIN"):
        mod.find_binary()
    monkeypatch.delenv("HIERREL_BIN")
    assert mod.find_binary() == on_path


def test_python_generate_uses_one_engine_and_returns_rooms_inline(tmp_path):
    hierrel = pytest.importorskip("hierrel")
    assert hierrel.find_binary.__module__ == "hierrel.engine" and hierrel.Engine.__module__ == "hierrel.engine"
    assert hierrel.binary() == hierrel.find_binary()
    a = hierrel.generate(room="bedroom", count=2, seed=1, steps=5)
    pid = hierrel.worker.default_engine().pid
    b = hierrel.generate(room="bedroom", count=2, seed=1, steps=5)
    assert pid is not None and hierrel.worker.default_engine().pid == pid
    assert [s.to_json() for s in a] == [s.to_json() for s in b] and len(a) == 2
    out = tmp_path / "g"
    c = hierrel.generate(room="bedroom", count=2, seed=1, steps=5, out=out)
    assert [s.to_json() for s in c] == [s.to_json() for s in a]
    assert (out / "sheet.png").exists() and (out / f"{a[0].id}.json").exists()
    with pytest.raises(hierrel.HierrelError, match="overwrite"):
        hierrel.generate(room="bedroom", count=2, seed=1, steps=5, out=out)
    assert len(hierrel.generate(room="bedroom", count=1, steps=5, out=out, overwrite=True)) == 1
    with pytest.raises(hierrel.HierrelError, match="generates bedroom"):
        hierrel.generate(model="bedroom-uncond", room="livingroom")
    assert hierrel.worker.default_engine().pid == pid  # an error answer keeps the engine
