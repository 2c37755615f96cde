#!/usr/bin/env bash
# Trains the shipped models (or the ones named) from examples/configs/ and packs each
# into assets/models/<name> (float16 weights, card, config, log, loss curve).
# Resumable: a killed run continues from its last checkpoint when this is rerun.
# Order matters: a model with stages of its own (examples/configs/<name>-stage1.toml,
# -stage2.toml, ...: the living-room pair has three since the night of 2026-12-25, the
# dining-room and bedroom pairs one) continues from them, each stage from the one before
# (out/train/<name>-stage<k>), trained here first (not shipped); the others train from
# scratch; and the floor-conditioned models warm-start from the packed unconditional ones
# (the living and bedroom floor pairs from the 30 k-step pairs they were trained from,
# kept in runs/{livingroom,bedroom}-uncond{,-baseline}-x0-30k). (The shared two-stage <room>-pretrain
# configurations serve examples/paper_ablation.sh only.)
#   examples/train_shipped.sh                      # all twelve, in dependency order
#   examples/train_shipped.sh bedroom-uncond ...   # some
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
bin=target/release/hierrel
names=("$@")
if [ ${#names[@]} -eq 0 ]; then
  for kind in uncond floor; do
    for room in bedroom livingroom diningroom; do
      names+=("$room-$kind" "$room-$kind-baseline")
    done
  done
fi
for name in "${names[@]}"; do
  k=1
  while [ -f "examples/configs/$name-stage$k.toml" ]; do
    "$bin" train --config "examples/configs/$name-stage$k.toml" --out "out/train/$name-stage$k" --resume
    k=$((k + 1))
  done
  "$bin" train --config "examples/configs/$name.toml" --out "out/train/$name" --resume
  "$bin" model pack "out/train/$name" --out "assets/models/$name" --name "$name"
done
