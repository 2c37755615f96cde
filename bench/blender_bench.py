"""Blender timings (BENCHMARKS.md): seconds from Generate to a furnished room in the
scene (the add-on's operator through its engine, shipped model, DDIM-50), and
headless renders per minute for each view.

    .venv/bin/python bench/blender_bench.py        (after `make build`)
"""

import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BIN = ROOT / "target" / "release" / "hierrel"

SESSION = """
import bpy, sys, time, json
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.extensions.package_install_files(filepath=sys.argv[1], repo="user_default", enable_on_install=True)
s = bpy.context.scene.hierrel
times = {}
for room in ("bedroom", "livingroom"):
    s.room_type = room
    runs = []
    for seed in range(5):
        s.seed = seed
        t0 = time.time()
        assert bpy.ops.hierrel.generate() == {"FINISHED"}
        runs.append(time.time() - t0)
    times[room] = runs
print("TIMES" + json.dumps(times))
"""


def main():
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        env = dict(os.environ, BLENDER_USER_RESOURCES=str(tmp / "user"), HIERREL_BIN=str(BIN))
        p = subprocess.run([sys.executable, str(ROOT / "scripts" / "build_addon.py"), "--out", str(tmp)],
                           check=True, capture_output=True, text=True)
        zip_path = Path(p.stdout.strip())
        p = subprocess.run([sys.executable, "-c", SESSION, str(zip_path)], capture_output=True, text=True, env=env)
        line = next(ln for ln in p.stdout.splitlines() if ln.startswith("TIMES"))
        import json

        times = json.loads(line[5:])
        print("| room | Generate → furnished room, median s (5 runs) | runs |\n|---|---:|---|")
        for room, runs in times.items():
            print(f"| {room} | {statistics.median(runs):.2f} | {' '.join(f'{r:.2f}' for r in runs)} |")
        scenes = tmp / "scenes"
        subprocess.run([str(BIN), "data", "synth", "--room", "livingroom", "--count", "20", "--seed", "3", "--out",
                        str(scenes)], check=True, capture_output=True)
        print("\n| view | engine | scenes | seconds | renders/min |\n|---|---|---:|---:|---:|")
        for view, engine, extra in [("fid", "workbench", []), ("view", "workbench", []),
                                    ("view", "cycles", ["--samples", "16"])]:
            out = tmp / f"r-{view}-{engine}"
            t0 = time.time()
            subprocess.run([sys.executable, str(ROOT / "blender_addon" / "render_farm.py"), "--scenes", str(scenes),
                            "--out", str(out), "--views", view, "--engine", engine, *extra],
                           check=True, capture_output=True, env=env)
            dt = time.time() - t0
            print(f"| {view} | {engine}{' 16 spp' if extra else ''} | 20 | {dt:.1f} | {20 * 60 / dt:.0f} |")


if __name__ == "__main__":
    main()
