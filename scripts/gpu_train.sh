#!/usr/bin/env bash
# Trains a model on a GPU (issue 15 §5). Run on a machine with an NVIDIA GPU and a
# hierrel binary linked against the libtorch of that machine's torch (tch 0.26 needs
# torch 2.13: `LIBTORCH_USE_PYTORCH=1 cargo build --release -p hierrel-cli` in a venv
# that has it; a machine with another torch needs the matching tch release).
#   scripts/gpu_train.sh CONFIG [RUN_FOLDER]
# 1. checks that CPU and GPU give the same losses on the first steps (float tolerance:
#    same batches, steps and noise, which come from seeded ChaCha streams, not from
#    the device's generator);
# 2. times a training step of the `small` and `paper` presets (the architectures bench);
# 3. trains CONFIG on the GPU into RUN_FOLDER (default out/train/<name>), resuming a
#    checkpoint there, then packs it into out/gpu/<name> (float16, ready to ship).
set -euo pipefail
cd "$(dirname "$0")/.."
cfg=${1:?usage: scripts/gpu_train.sh CONFIG [RUN_FOLDER]}
bin=${HIERREL_BIN:-target/release/hierrel}
py=${PYTHON:-python3}
if torch_lib=$("$py" -c 'import torch, os; print(os.path.join(os.path.dirname(torch.__file__), "lib"))' 2>/dev/null); then
  export LD_LIBRARY_PATH="$torch_lib:${LD_LIBRARY_PATH:-}"
fi
command -v nvidia-smi > /dev/null && nvidia-smi --query-gpu=name,memory.total --format=csv,noheader
name=$(sed -n 's/^name = "\(.*\)"/\1/p' "$cfg" | head -1)
run=${2:-out/train/$name}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
# 1. CPU vs GPU on the first 5 steps.
sed -E 's/^steps = .*/steps = 5/; s/^checkpoint_every = .*/checkpoint_every = 5/; /^init_from/d' "$cfg" > "$tmp/first.toml"
"$bin" train --config "$tmp/first.toml" --out "$tmp/cpu" --cpu > /dev/null
"$bin" train --config "$tmp/first.toml" --out "$tmp/gpu" > "$tmp/gpu.txt"
grep -q "Cuda" "$tmp/gpu.txt" || { echo "no GPU selected:"; cat "$tmp/gpu.txt"; exit 1; }
"$py" - "$tmp/cpu/log.jsonl" "$tmp/gpu/log.jsonl" <<'PY'
import json, sys
a = [json.loads(l) for l in open(sys.argv[1])]
b = [json.loads(l) for l in open(sys.argv[2])]
worst = max(abs(x["loss"] - y["loss"]) / max(1e-12, abs(x["loss"])) for x, y in zip(a, b))
print(f"first {len(a)} steps, CPU vs GPU loss: largest relative difference {worst:.2e}")
sys.exit(0 if worst < 1e-3 else 1)
PY
# 2. Step times.
if command -v cargo > /dev/null; then
  HIERREL_QUICK=1 cargo bench -p hierrel-model --bench architectures
else
  echo "(no cargo here: step times skipped)"
fi
# 3. Train and pack.
resume=(); [ -f "$run/checkpoint/model.json" ] && resume=(--resume)
"$bin" train --config "$cfg" --out "$run" "${resume[@]}"
"$bin" model pack "$run" --out "out/gpu/$name"
