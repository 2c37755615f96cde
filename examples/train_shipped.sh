#!/usr/bin/env bash
# Trains the shipped models (or the ones named) from examples/configs/ and packs each
# into assets/models/<name> (float16 weights, card, config, log, loss curve).
# Resumable: a killed run continues from its last checkpoint when this is rerun.
# Order matters: a model with its own stage 1 (examples/configs/<name>-stage1.toml: the
# living-room pair since 2026-12-24) continues from that run, out/train/<name>-stage1,
# trained here first (not shipped); a <room>-uncond[-baseline] config with `init_from`
# and no stage 1 of its own continues from the shared stage-1 run out/train/<room>-pretrain
# (the version-3 bedroom and dining-room pairs train from scratch and need none); and the
# floor-conditioned models warm-start from the packed unconditional ones.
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
declare -A pretrained=()
for name in "${names[@]}"; do
  if [ -f "examples/configs/$name-stage1.toml" ]; then
    "$bin" train --config "examples/configs/$name-stage1.toml" --out "out/train/$name-stage1" --resume
  fi
  case $name in
    *-uncond|*-uncond-baseline)
      pre=${name%-uncond*}-pretrain
      # Once per invocation: the triplet model and its baseline share stage 1.
      if [ -z "${pretrained[$pre]:-}" ] && [ ! -f "examples/configs/$name-stage1.toml" ] \
        && grep -q '^init_from' "examples/configs/$name.toml"; then
        "$bin" train --config "examples/configs/$pre.toml" --out "out/train/$pre" --resume
        pretrained[$pre]=1
      fi ;;
  esac
  "$bin" train --config "examples/configs/$name.toml" --out "out/train/$name" --resume
  "$bin" model pack "out/train/$name" --out "assets/models/$name" --name "$name"
done
