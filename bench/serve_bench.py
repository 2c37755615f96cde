"""The persistent engine against a process per request, and concurrent generate
processes against the same run one after another (issue 18's measurements).

Usage: python bench/serve_bench.py [--rounds 15] [--model bedroom-uncond] [--farm-count 25]

1. Interleaved rounds of one guided bedroom: `hierrel generate --count 1` as a new
   process (start, model load, sampling, files) against the same request sent to one
   warm `hierrel serve` through hierrel.engine.Engine. Medians and their ratio;
   requests per second of the engine.
2. A render-farm node: four `hierrel generate --count N` processes started together
   (default --threads: each takes the cores idle at its start) against the same four
   run one after another. Wall-clock totals and their ratio (goal: ≤ 1).

Prints one JSON line with every figure.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "rust" / "hierrel-py" / "python"))
from hierrel.engine import Engine, find_binary  # noqa: E402


def run_process(binary: Path, model: str, seed: int, out: Path, count: int = 1, threads=None) -> None:
    args = [str(binary), "generate", "--model", model, "--count", str(count), "--seed", str(seed),
            "--no-render", "--overwrite", "--out", str(out)]
    if threads:
        args += ["--threads", str(threads)]
    subprocess.run(args, check=True, capture_output=True)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--rounds", type=int, default=15)
    ap.add_argument("--model", default="bedroom-uncond")
    ap.add_argument("--farm-count", type=int, default=25)
    a = ap.parse_args()
    binary = find_binary()
    tmp = Path(tempfile.mkdtemp(prefix="serve-bench-"))
    proc_s, serve_s, sample_s = [], [], []
    with Engine(binary=str(binary)) as eng:
        eng.generate({"model": a.model, "count": 1, "seed": 0, "render": False})  # load once
        for i in range(a.rounds):
            t0 = time.perf_counter()
            run_process(binary, a.model, i, tmp / "proc")
            proc_s.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            res = eng.generate({"model": a.model, "count": 1, "seed": i, "render": False})
            serve_s.append(time.perf_counter() - t0)
            sample_s.append(res["seconds"])
    farm = {}
    for mode in ("sequential", "concurrent", "sequential2", "concurrent2"):
        t0 = time.perf_counter()
        if mode.startswith("sequential"):
            for k in range(4):
                run_process(binary, a.model, 100 + k, tmp / f"farm{k}", a.farm_count)
        else:
            procs = [subprocess.Popen([str(binary), "generate", "--model", a.model, "--count", str(a.farm_count),
                                       "--seed", str(100 + k), "--no-render", "--overwrite", "--out",
                                       str(tmp / f"farm{k}")], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
                     for k in range(4)]
            for p in procs:
                if p.wait() != 0:
                    raise SystemExit(f"a concurrent generate failed ({p.returncode})")
        farm[mode] = time.perf_counter() - t0
    seq = statistics.median([farm["sequential"], farm["sequential2"]])
    con = statistics.median([farm["concurrent"], farm["concurrent2"]])
    med = statistics.median
    print(json.dumps({
        "model": a.model,
        "rounds": a.rounds,
        "process_per_request_s": round(med(proc_s), 4),
        "serve_request_s": round(med(serve_s), 4),
        "serve_over_process": round(med(serve_s) / med(proc_s), 3),
        "serve_requests_per_s": round(1.0 / med(serve_s), 2),
        "serve_sampling_s": round(med(sample_s), 4),
        "farm_rooms_per_process": a.farm_count,
        "farm_sequential_s": round(seq, 2),
        "farm_concurrent_s": round(con, 2),
        "farm_concurrent_over_sequential": round(con / seq, 3),
        "farm_runs": {k: round(v, 2) for k, v in farm.items()},
    }))


if __name__ == "__main__":
    main()
