#!/usr/bin/env bash
# The paper's floor-conditioned table on our data: the shipped floor-conditioned
# models (with / without triplet losses), one room per held-out test floor plan of
# the default synthetic set, scored with R_out against the training rooms.
#   examples/paper_floor.sh [room ...]
source "$(dirname "${BASH_SOURCE[0]}")/paper_common.sh"
for room in "${rooms[@]}"; do
  data=$(paper_data "$room")
  floors=$(paper_test_floors "$room")
  n=$(.venv/bin/python -c "import json,sys; print(len(json.load(open(sys.argv[1]))['scenes']))" "$floors/scenes.json")
  for model in "$room-floor-baseline" "$room-floor"; do
    gen=out/paper/floor/$model/rooms
    rm -rf "$gen"
    "$bin" generate --overwrite --guidance "$guidance" --model "$model" --floor "$floors" --count "$n" --seed 1 --no-render --out "$gen"
    "$bin" eval --generated "$gen" --reference "$data" --floor-conditioned --out "out/paper/floor/$model"
  done
done
