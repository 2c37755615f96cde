#!/usr/bin/env bash
# Trains the shipped models (or the ones named) from examples/configs/ and packs each
# into assets/models/<name> (float16 weights, card, config, log, loss curve).
# Resumable: a killed run continues from its last checkpoint when this is rerun.
# Order matters: a <room>-uncond[-baseline] config with `init_from` continues from the
# stage-1 run out/train/<room>-pretrain (trained here, not shipped; the version-3 bedroom
# and living-room pairs train from scratch and need none), and the floor-conditioned models warm-start
# from the packed unconditional ones.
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
  case $name in
    *-uncond|*-uncond-baseline)
      pre=${name%-uncond*}-pretrain
      # Once per invocation: the triplet model and its baseline share stage 1.
      if [ -z "${pretrained[$pre]:-}" ] && grep -q '^init_from' "examples/configs/$name.toml"; then
        "$bin" train --config "examples/configs/$pre.toml" --out "out/train/$pre" --resume
        pretrained[$pre]=1
      fi ;;
  esac
  "$bin" train --config "examples/configs/$name.toml" --out "out/train/$name" --resume
  "$bin" model pack "out/train/$name" --out "assets/models/$name" --name "$name"
done
