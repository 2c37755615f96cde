"""The client of ``hierrel serve``, the persistent engine (docs/serve.md).

Standard library only: this file is the ``hierrel.engine`` module of the Python
package and is copied, unchanged, into the Blender add-on's zip (where it is
``<add-on>.engine``), so it imports neither ``_hierrel`` nor ``bpy``.

* :func:`find_binary` — the one place that finds the ``hierrel`` executable.
* :class:`Engine` — one ``hierrel serve`` process, started on first use and again
  after it died: :meth:`Engine.request` blocks, :meth:`Engine.submit` +
  :meth:`Engine.poll` serve timers and modal operators.

Every failure raises :class:`EngineError`: an ``error`` answer with the engine's
message unchanged; an engine that exited during a request with the tail of its
stderr; a request that took longer than its timeout (the engine is then stopped,
so the next request starts a fresh one).
"""

from __future__ import annotations

import collections
import importlib.util
import itertools
import json
import os
import queue
import shutil
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Optional, Sequence, Union

#: Seconds a request may take before the engine is stopped and the request fails;
#: the one timeout of the Python package and the Blender add-on.
REQUEST_TIMEOUT = 600.0
#: The protocol version this client speaks (the ``version`` op's ``protocol``).
PROTOCOL = 1
#: Seconds :meth:`Engine.close` waits for the engine to exit before killing it.
CLOSE_TIMEOUT = 10.0
#: Seconds a dead engine's exit status and its reader threads are waited for (the
#: process has closed its output already, so these are short): the exit status,
#: the forced kill, the stderr reader and the stdout reader.
EXIT_WAIT = 5.0
KILL_WAIT = 10.0
STDERR_JOIN = 1.0
STDOUT_JOIN = 2.0
#: Characters of the engine's stderr kept for error messages.
STDERR_TAIL = 4000

_EXE = "hierrel.exe" if os.name == "nt" else "hierrel"

ProgressCallback = Callable[[int, int], None]


class EngineError(RuntimeError):
    """A request failed: the engine's error message, or what happened to the engine."""


def _executable(p: Path) -> bool:
    return p.is_file() and os.access(p, os.X_OK)


def _package_dirs() -> list[Path]:
    """Folders that may hold a bundled ``bin/hierrel``: this file's folder (the
    installed ``hierrel`` package, or the add-on this file was copied into) and the
    ``hierrel`` package importable here (found without importing it)."""
    dirs = [bundled_binary().parent.parent]
    try:
        spec = importlib.util.find_spec("hierrel")
    except (ImportError, ValueError):
        spec = None
    for loc in (spec.submodule_search_locations or []) if spec is not None else []:
        d = Path(loc).resolve()
        if d not in dirs:
            dirs.append(d)
    return dirs


def bundled_binary() -> Path:
    """Where the wheel puts the engine: ``bin/hierrel`` beside this file."""
    return Path(__file__).resolve().parent / "bin" / _EXE


def tree_binary() -> Optional[Path]:
    """``target/release/hierrel`` of the nearest source tree above this file, if built."""
    for parent in Path(__file__).resolve().parents:
        p = parent / "target" / "release" / _EXE
        if _executable(p):
            return p
    return None


def find_binary(preference: Union[str, os.PathLike, None] = "", preference_name: str = "the given path") -> Path:
    """The ``hierrel`` executable, looked for in this order:

    1. ``preference``, a path given by the caller (e.g. the add-on preference);
    2. ``$HIERREL_BIN``;
    3. ``bin/hierrel`` inside the installed ``hierrel`` package (the wheel's binary);
    4. ``target/release/hierrel`` of a source tree above this file;
    5. ``hierrel`` on ``PATH``.

    A preference or ``$HIERREL_BIN`` that is set but not an executable file is an
    error (it is never skipped silently). Raises :class:`EngineError` naming every
    place tried when none holds the executable (the preference as
    ``preference_name``)."""
    tried = []
    for what, value in ((preference_name, preference), ("$HIERREL_BIN", os.environ.get("HIERREL_BIN", ""))):
        if value:
            p = Path(os.path.expanduser(os.fspath(value)))
            if _executable(p):
                return p
            raise EngineError(f"hierrel engine not found or not executable: {p} ({what})")
        tried.append(f"{what} (not set)")
    for d in _package_dirs():
        p = d / "bin" / _EXE
        if _executable(p):
            return p
        tried.append(str(p))
    built = tree_binary()
    if built is not None:
        return built
    tried.append("target/release/hierrel of a source tree above " + str(Path(__file__).resolve().parent))
    found = shutil.which("hierrel")
    if found:
        return Path(found)
    tried.append("hierrel on PATH")
    raise EngineError(
        "hierrel engine not found; tried " + ", ".join(tried)
        + ": build it (make build), install the hierrel package, or give its path"
    )


_EOF = object()


@dataclass
class Handle:
    """One message in flight (from :meth:`Engine.submit`); :meth:`Engine.poll` advances it.

    ``progress`` is the last ``(done, total)`` of a generate; ``result`` the result
    answer once it came; ``error`` the :class:`EngineError` it ended with."""

    id: int
    op: str
    deadline: float
    timeout: float
    on_progress: Optional[ProgressCallback] = None
    progress: Optional[tuple[int, int]] = None
    result: Optional[dict] = None
    error: Optional[EngineError] = None
    answers: "queue.Queue[Any]" = field(default_factory=queue.Queue, repr=False)
    process: Optional["_Process"] = field(default=None, repr=False)

    @property
    def done(self) -> bool:
        return self.result is not None or self.error is not None


class _Process:
    """One running ``hierrel serve``: the child, a thread reading its answers (routed
    to the handles by ``id``) and one keeping the tail of its stderr."""

    def __init__(self, argv: list[str], env: Optional[dict], cwd: Optional[str]):
        try:
            self.proc = subprocess.Popen(
                argv, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env, cwd=cwd
            )
        except OSError as e:
            raise EngineError(f"could not start the hierrel engine {argv[0]}: {e}") from e
        self.argv = argv
        self.lock = threading.Lock()
        self.write_lock = threading.Lock()
        self.pending: "collections.OrderedDict[int, Handle]" = collections.OrderedDict()
        self.stderr_tail: collections.deque[str] = collections.deque()
        self._stderr_len = 0
        self.eof = threading.Event()
        self._err_thread = threading.Thread(target=self._read_stderr, name="hierrel-engine-stderr", daemon=True)
        self._out_thread = threading.Thread(target=self._read_stdout, name="hierrel-engine-stdout", daemon=True)
        self._err_thread.start()
        self._out_thread.start()

    @property
    def pid(self) -> int:
        return self.proc.pid

    def alive(self) -> bool:
        return self.proc.poll() is None and not self.eof.is_set()

    def _read_stderr(self) -> None:
        assert self.proc.stderr is not None
        for raw in self.proc.stderr:
            line = raw.decode("utf-8", "replace")
            with self.lock:
                self.stderr_tail.append(line)
                self._stderr_len += len(line)
                while self._stderr_len > STDERR_TAIL and len(self.stderr_tail) > 1:
                    self._stderr_len -= len(self.stderr_tail.popleft())

    def _read_stdout(self) -> None:
        assert self.proc.stdout is not None
        for raw in self.proc.stdout:
            try:
                answer = json.loads(raw)
            except ValueError:
                answer = {"type": "error", "id": None, "message": f"the engine wrote a line that is not JSON: {raw[:200]!r}"}
            if not isinstance(answer, dict):
                continue
            aid = answer.get("id")
            with self.lock:
                if aid is None:
                    # An answer without a readable id answers the oldest message (the
                    # engine handles them in order).
                    h = next(iter(self.pending.values()), None)
                else:
                    h = self.pending.get(aid) if type(aid) is int else None
                if h is not None and answer.get("type") in ("result", "error"):
                    self.pending.pop(h.id, None)
            if h is not None:
                h.answers.put(answer)
        self.eof.set()
        with self.lock:
            left = list(self.pending.values())
            self.pending.clear()
        for h in left:
            h.answers.put(_EOF)

    def stderr_text(self) -> str:
        self._err_thread.join(timeout=STDERR_JOIN)
        with self.lock:
            return "".join(self.stderr_tail).strip()

    def send(self, h: Handle, line: bytes) -> None:
        """Writes one message line for handle `h` (registered first, so no answer is missed)."""
        with self.lock:
            self.pending[h.id] = h
        h.process = self
        try:
            assert self.proc.stdin is not None
            with self.write_lock:
                self.proc.stdin.write(line)
                self.proc.stdin.flush()
        except (OSError, ValueError):
            with self.lock:
                self.pending.pop(h.id, None)
            raise

    def died(self) -> str:
        """What happened to a process whose output ended: its exit status and stderr."""
        try:
            rc = self.proc.wait(timeout=EXIT_WAIT)
        except subprocess.TimeoutExpired:
            self.kill()
            rc = self.proc.returncode
        status = f"was killed by signal {-rc}" if rc is not None and rc < 0 else f"exited with status {rc}"
        tail = self.stderr_text()
        return f"the hierrel engine ({self.argv[0]}) {status}" + (f"; its last messages:\n{tail}" if tail else "")

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
        try:
            self.proc.wait(timeout=KILL_WAIT)
        except subprocess.TimeoutExpired:
            pass
        for s in (self.proc.stdin,):
            try:
                if s is not None:
                    s.close()
            except OSError:
                pass

    def close(self, timeout: float) -> Optional[int]:
        """Sends shutdown, closes stdin, waits; kills after `timeout`. The exit status."""
        if self.proc.poll() is None:
            try:
                assert self.proc.stdin is not None
                with self.write_lock:
                    self.proc.stdin.write(b'{"op": "shutdown", "id": "close"}\n')
                    self.proc.stdin.flush()
                    self.proc.stdin.close()
            except (OSError, ValueError):
                pass
            try:
                self.proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                self.kill()
        self._out_thread.join(timeout=STDOUT_JOIN)
        return self.proc.returncode


class Engine:
    """One ``hierrel serve`` process, started on the first request (and again on the
    request after it died, was killed or timed out). Thread-safe; also a context
    manager (``with Engine() as e: ...`` closes it).

    ``binary``: the executable (default: :func:`find_binary` of ``preference`` when
    the engine starts); ``args``: extra ``hierrel serve`` arguments (``--threads``,
    ``--cpu``); ``env`` / ``cwd``: the child's environment and working directory
    (relative paths in requests are the engine's, so give absolute ones)."""

    def __init__(
        self,
        binary: Union[str, os.PathLike, None] = None,
        args: Sequence[str] = (),
        preference: Union[str, os.PathLike, None] = "",
        env: Optional[dict] = None,
        cwd: Union[str, os.PathLike, None] = None,
    ):
        self.binary = Path(binary) if binary else None
        self.preference = preference
        self.args = list(args)
        self.env = env
        self.cwd = os.fspath(cwd) if cwd is not None else None
        self._proc: Optional[_Process] = None
        self._lock = threading.RLock()
        self._ids = itertools.count(1)

    # Life cycle ---------------------------------------------------------------

    def _process(self) -> _Process:
        with self._lock:
            if self._proc is None or not self._proc.alive():
                if self._proc is not None:
                    self._proc.kill()
                exe = self.binary or find_binary(self.preference)
                self._proc = _Process([str(exe), "serve", *self.args], self.env, self.cwd)
            return self._proc

    def start(self) -> "Engine":
        """Starts the engine now (it otherwise starts on the first request)."""
        self._process()
        return self

    @property
    def pid(self) -> Optional[int]:
        """The running engine's process id (None when none runs)."""
        with self._lock:
            return self._proc.pid if self._proc is not None and self._proc.alive() else None

    @property
    def running(self) -> bool:
        return self.pid is not None

    def kill(self) -> None:
        """Stops the engine at once (SIGKILL); requests in flight fail, the next one
        starts a new engine."""
        with self._lock:
            p, self._proc = self._proc, None
        if p is not None:
            p.kill()

    def close(self, timeout: float = CLOSE_TIMEOUT) -> Optional[int]:
        """Sends ``shutdown`` and waits for the engine to exit (kills it after
        ``timeout`` s); returns its exit status (None when none ran)."""
        with self._lock:
            p, self._proc = self._proc, None
        return p.close(timeout) if p is not None else None

    def __enter__(self) -> "Engine":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # Requests -----------------------------------------------------------------

    def submit(
        self, msg: dict, timeout: float = REQUEST_TIMEOUT, on_progress: Optional[ProgressCallback] = None
    ) -> Handle:
        """Sends one message (its ``id`` is set here) and returns at once; advance
        the returned handle with :meth:`poll`. Starts the engine if none runs."""
        if not isinstance(msg, dict) or "op" not in msg:
            raise EngineError("message: expected a dict with 'op'")
        h = Handle(id=next(self._ids), op=str(msg["op"]), deadline=time.monotonic() + timeout, timeout=timeout,
                   on_progress=on_progress)
        try:
            line = json.dumps({**msg, "id": h.id}, ensure_ascii=False, allow_nan=False).encode("utf-8") + b"\n"
        except (TypeError, ValueError) as e:
            raise EngineError(f"message: not representable as JSON ({e})") from e
        for attempt in (0, 1):
            p = self._process()
            try:
                p.send(h, line)
                return h
            except (OSError, ValueError):
                # The engine died before it read the message: start a new one, once.
                with self._lock:
                    if self._proc is p:
                        self._proc = None
                if attempt == 1:
                    raise EngineError(p.died()) from None
                p.kill()
        raise AssertionError("unreachable")

    def poll(self, handle: Handle, wait: float = 0.0) -> Optional[dict]:
        """Advances a submitted message: ``None`` while it runs (progress answers
        update ``handle.progress`` and call its ``on_progress``), its result answer
        once done. Raises :class:`EngineError` for an error answer (the engine's
        message), an engine that exited, or a request past its timeout (the engine
        is then killed). Waits up to ``wait`` seconds for an answer."""
        if handle.result is not None:
            return handle.result
        if handle.error is not None:
            raise handle.error
        end = time.monotonic() + max(0.0, wait)
        while True:
            left = min(end, handle.deadline) - time.monotonic()
            try:
                answer = handle.answers.get(timeout=left) if left > 0 else handle.answers.get_nowait()
            except queue.Empty:
                if time.monotonic() >= handle.deadline:
                    if handle.process is not None:
                        with self._lock:
                            if self._proc is handle.process:
                                self._proc = None
                        handle.process.kill()
                    handle.error = EngineError(
                        f"the hierrel engine did not answer '{handle.op}' within {handle.timeout:g} s; it was "
                        "stopped (the next request starts a new one)"
                    )
                    raise handle.error
                return None
            if answer is _EOF:
                assert handle.process is not None
                handle.error = EngineError(f"{handle.process.died()}\n(during '{handle.op}'; the next request starts a new engine)")
                raise handle.error
            kind = answer.get("type")
            if kind == "progress":
                done, total = int(answer.get("done", 0)), int(answer.get("total", 0))
                handle.progress = (done, total)
                if handle.on_progress is not None:
                    handle.on_progress(done, total)
                continue
            if kind == "error":
                handle.error = EngineError(str(answer.get("message", "the engine answered an error without a message")))
                raise handle.error
            if kind == "result":
                handle.result = answer
                return answer
            # An answer type this client does not know: skipped (newer engines may add some).

    def wait(self, handle: Handle) -> dict:
        """Blocks until the submitted message is answered (see :meth:`poll`)."""
        try:
            while True:
                r = self.poll(handle, wait=0.5)
                if r is not None:
                    return r
        except KeyboardInterrupt:
            # The caller gave up on the request: stop the engine working on it.
            self.kill()
            raise

    def request(
        self, msg: dict, timeout: float = REQUEST_TIMEOUT, on_progress: Optional[ProgressCallback] = None
    ) -> dict:
        """Sends one message and returns its result answer (blocking); see :meth:`poll`."""
        return self.wait(self.submit(msg, timeout=timeout, on_progress=on_progress))

    def generate(self, request: dict, timeout: float = REQUEST_TIMEOUT,
                 on_progress: Optional[ProgressCallback] = None) -> dict:
        """The result of one generation request (``rooms``, ``settle``, ``seconds``)."""
        return self.request({"op": "generate", "request": request}, timeout=timeout, on_progress=on_progress)

    def export(self, rooms: list, out: Union[str, os.PathLike], library: Union[str, os.PathLike, None] = None,
               retrieval: Optional[str] = None, timeout: float = REQUEST_TIMEOUT) -> list[Path]:
        """Writes ``rooms`` (scene documents) as ``<out>/<stem>.glb``; the paths, in order."""
        return [Path(p) for p in self.request(export_message(rooms, out, library, retrieval), timeout=timeout)["files"]]

    def version(self, timeout: float = 60.0) -> dict:
        """The ``version`` answer: ``version`` (the engine's) and ``protocol``."""
        return self.request({"op": "version"}, timeout=timeout)


def export_message(rooms: list, out: Union[str, os.PathLike], library: Union[str, os.PathLike, None] = None,
                   retrieval: Optional[str] = None) -> dict:
    """The ``export`` message for ``rooms`` into folder ``out`` (absolute paths sent)."""
    msg: dict = {"op": "export", "rooms": list(rooms), "out": os.path.abspath(os.fspath(out))}
    if library:
        msg["library"] = os.path.abspath(os.fspath(library))
    if retrieval:
        msg["retrieval"] = retrieval
    return msg


if __name__ == "__main__":  # pragma: no cover - a manual check: python engine.py
    with Engine() as _e:
        print(find_binary(), _e.version(), file=sys.stdout)
