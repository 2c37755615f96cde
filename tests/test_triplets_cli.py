"""End-to-end tests of `hierrel triplets`: pictures, cache, statistics, errors."""

import json

import numpy as np
from PIL import Image


def test_draw_each_kind(hierrel, bedrooms, tmp_path):
    p = hierrel("triplets", bedrooms, "--index", "2", "--out", tmp_path / "all.png")
    assert "regions" in p.stdout and "O2R" in p.stdout
    img = np.asarray(Image.open(tmp_path / "all.png").convert("RGB"))
    assert img.shape == (640, 640, 3)
    for kind, colour in [("o2r", (235, 120, 0)), ("o2o", (20, 60, 220))]:
        hierrel("triplets", bedrooms, "--index", "2", "--kind", kind, "--out", tmp_path / f"{kind}.png")
        im = np.asarray(Image.open(tmp_path / f"{kind}.png").convert("RGB")).reshape(-1, 3)
        assert (im == colour).all(1).sum() > 50, kind


def test_extract_caches_and_invalidates(hierrel, bedrooms, tmp_path):
    import shutil

    d = tmp_path / "set"
    shutil.copytree(bedrooms, d)
    assert "(Built" in hierrel("triplets", "extract", d).stdout
    assert "(Hit" in hierrel("triplets", "extract", d).stdout
    cache = json.loads((d / "triplets.json").read_text())
    assert cache["format"] == "hierrel.triplets" and cache["version"] == 2
    assert len(cache["rooms"]) == 40
    kinds = {t["kind"] for r in cache["rooms"] for t in r["triplets"]}
    assert kinds == {"o2r", "o2o", "c2c"}
    # Other parameters or other data rebuild the cache.
    assert "(Rebuilt" in hierrel("triplets", "extract", d, "--eps", "1.2").stdout
    s = json.loads((d / "scenes.json").read_text())
    s["scenes"] = s["scenes"][:10]
    (d / "scenes.json").write_text(json.dumps(s))
    assert "10 rooms" in hierrel("triplets", "extract", d, "--eps", "1.2").stdout


def test_stats_report(hierrel, bedrooms):
    p = hierrel("triplets", "stats", bedrooms, "--o2o", "wdt")
    assert "objects unconnected by WDT" in p.stdout and "| O2O triplets |" in p.stdout


def test_bad_triplet_arguments(hierrel, bedrooms, tmp_path):
    p = hierrel("triplets", bedrooms, "--index", "99", "--out", tmp_path / "x.png", check=False)
    assert p.returncode == 1 and "--index 99" in p.stderr
    p = hierrel("triplets", bedrooms, "--kind", "o2r,o3o", "--out", tmp_path / "x.png", check=False)
    assert p.returncode == 2 and "o3o" in p.stderr and "c2c" in p.stderr, p.stderr
    p = hierrel("triplets", bedrooms, "--o2o", "magic", "--out", tmp_path / "x.png", check=False)
    assert p.returncode == 2 and "magic" in p.stderr
    p = hierrel("triplets", "stats", tmp_path / "missing", check=False)
    assert p.returncode == 1 and "missing" in p.stderr
