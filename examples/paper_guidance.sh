#!/usr/bin/env bash
# The guidance ablation (docs/results.md): for each shipped model, 1000 rooms per row
# — raw / collision guidance only / floor guidance only (floor models) / all / all +
# settle (the default) / settle alone (the calibration: a post-hoc push-apart) —
# scored by `hierrel eval` against the training rooms (floor models on the held-out
# test floors). Image metrics (FID, KID, SCA) for raw, settle alone and the default;
# the other rows geometric only. Seed from $SEED (default 1).
#   examples/paper_guidance.sh [room ...]
# Writes out/paper/guidance/<model>/<row>/{metrics.json,metrics.md,...}.
source "$(dirname "${BASH_SOURCE[0]}")/paper_common.sh"
n=${PAPER_COUNT:-1000}
seed=${SEED:-1}
row() { # row MODEL NAME FULL(0/1) FLOORARGS... -- GENERATE ARGS...
  local model=$1 name=$2 full=$3; shift 3
  local floor=() ev=()
  while [ "$1" != "--" ]; do floor+=("$1"); shift; done; shift
  local dir=out/paper/guidance/$model/s$seed/$name
  [ -f "$dir/metrics.json" ] && return 0
  rm -rf "$dir/rooms"
  "$bin" generate --overwrite --model "$model" "${floor[@]}" --count "$n" --seed "$seed" --no-render "$@" --out "$dir/rooms" | tail -1
  [ "$full" = 1 ] || ev+=(--geometric-only)
  [ ${#floor[@]} -gt 0 ] && ev+=(--floor-conditioned)
  "$bin" eval --generated "$dir/rooms" --reference "$data" "${ev[@]}" --out "$dir" > /dev/null
}
# Rows in order of importance (each room: the default and raw first), so a cut-short
# run still has the headline comparison. settle-only is the calibration (a plain
# post-hoc push-apart); settle-square the same with near-axis yaws squared up;
# all-settle-square the default with them squared up (--square-up true).
for room in "${rooms[@]}"; do
  data=$(paper_data "$room")
  f=(--floor "$(paper_test_floors "$room")")
  for m in "$room-uncond" "$room-floor"; do
    fl=(); [ "$m" = "$room-floor" ] && fl=("${f[@]}")
    row "$m" all-settle 1 "${fl[@]}" -- --guidance all
    row "$m" raw 1 "${fl[@]}" -- --guidance none
    row "$m" settle-only 1 "${fl[@]}" -- --guidance none --settle true
    row "$m" all-settle-square 1 "${fl[@]}" -- --guidance all --square-up true
    row "$m" settle-square 0 "${fl[@]}" -- --guidance none --settle true --square-up true
  done
  row "$room-uncond" collision 0 -- --guidance collision --settle false
  row "$room-floor" collision 0 "${f[@]}" -- --guidance collision --settle false
  row "$room-floor" floor 0 "${f[@]}" -- --guidance floor --settle false
  row "$room-floor" all 0 "${f[@]}" -- --guidance all --settle false
  for model in "$room-uncond-baseline" "$room-floor-baseline"; do
    fl=(); [ "$model" = "$room-floor-baseline" ] && fl=("${f[@]}")
    row "$model" all-settle 0 "${fl[@]}" -- --guidance all
    row "$model" raw 0 "${fl[@]}" -- --guidance none
  done
done
