#!/usr/bin/env bash
# The paper's rearrangement table on our data: every held-out test room's objects
# (classes, sizes, features) re-placed by the shipped unconditional models with and
# without triplet losses, scored against the training rooms. Each seed in SEEDS
# (default "1") re-places every room once, each room with its own --seed
# (paper_per_room: S*100000+k for room k of seed S; one --seed for every room gave
# all 200 rooms of a seed the same starting noise, and seeds that differed far beyond
# the rooms' own spread: Col_obj 0.12 / 0.12 / 0.27 on bedroom seeds 1-3).
#   examples/paper_rearrange.sh [room ...]          (PAPER_COUNT: rooms per set, default 200)
# Writes out/paper/rearrange/<model>-s<seed>/metrics.* (results_table.py --seeds).
source "$(dirname "${BASH_SOURCE[0]}")/paper_common.sh"
n=${PAPER_COUNT:-200}
seeds=(${SEEDS:-1})
for room in "${rooms[@]}"; do
  data=$(paper_data "$room")
  given=out/paper/rearrange/$room-given
  paper_test_rooms "$data" "$given" "$n"
  for model in "$room-uncond-baseline" "$room-uncond"; do
    for seed in "${seeds[@]}"; do
      out=out/paper/rearrange/$model-s$seed
      [ -f "$out/metrics.json" ] && continue
      gen=$out/rooms
      paper_per_room "$model" --objects "$given" "$gen" "$seed" "$guidance"
      "$bin" eval --generated "$gen" --reference "$data" --out "$out" > /dev/null
      rm -rf "$gen"
    done
  done
done
