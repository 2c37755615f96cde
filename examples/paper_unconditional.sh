#!/usr/bin/env bash
# The paper's unconditional table on our data: for each room type, the shipped model
# trained with the three triplet losses against the same model trained without them
# (both from examples/train_shipped.sh), 1000 generated rooms each, scored by
# `hierrel eval` against the training rooms of the default synthetic set.
#   examples/paper_unconditional.sh [room ...]     (default: all three)
# Writes out/paper/uncond/<model>/{metrics.json,metrics.md,kde.png,angles.png,sheet.png}.
source "$(dirname "${BASH_SOURCE[0]}")/paper_common.sh"
n=${PAPER_COUNT:-1000}
for room in "${rooms[@]}"; do
  data=$(paper_data "$room")
  for model in "$room-uncond-baseline" "$room-uncond"; do
    gen=out/paper/uncond/$model/rooms
    rm -rf "$gen"
    "$bin" generate --overwrite --guidance "$guidance" --model "$model" --count "$n" --seed 1 --eta 1 --no-render --out "$gen"
    "$bin" eval --generated "$gen" --reference "$data" --out "out/paper/uncond/$model"
  done
done
