"""Shared fixtures for the end-to-end tests: the built `hierrel` binary."""

import json
import os
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BIN = ROOT / "target" / "release" / "hierrel"


@pytest.fixture(scope="session")
def hierrel():
    if not BIN.exists():
        pytest.fail(f"{BIN} is missing: run `make build` first (make test does)")

    def run(*args, check=True):
        # A clean environment: the binary must find libtorch by itself (rpath).
        env = {"PATH": "/usr/bin:/bin", "HOME": os.environ.get("HOME", "/root")}
        p = subprocess.run([str(BIN), *map(str, args)], capture_output=True, text=True, env=env)
        if check and p.returncode != 0:
            raise AssertionError(f"hierrel {' '.join(map(str, args))} failed ({p.returncode}):\n{p.stderr}")
        assert "panicked" not in p.stderr, p.stderr
        return p

    return run


@pytest.fixture(scope="session")
def bedrooms(hierrel, tmp_path_factory):
    d = tmp_path_factory.mktemp("bedrooms")
    hierrel("data", "synth", "--room", "bedroom", "--count", "40", "--seed", "11", "--out", d)
    return d


def load_set(d):
    return json.loads((Path(d) / "scenes.json").read_text())
