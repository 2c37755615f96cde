#!/usr/bin/env bash
# Rearrangement and completion with and without physical guidance (docs/results.md,
# "Physical guidance"): each held-out test room's objects re-placed (rearrangement),
# and each test room completed from its first two objects (completion), by the
# shipped <room>-uncond, raw (--guidance none) and with the default guidance + settle.
#   examples/paper_tasks.sh [room ...]          (PAPER_COUNT: rooms per set, default 200)
# Writes out/paper/tasks/<room>/<task>-<raw|guided>/{metrics.json,...}.
source "$(dirname "${BASH_SOURCE[0]}")/paper_common.sh"
n=${PAPER_COUNT:-200}
for room in "${rooms[@]}"; do
  data=$(paper_data "$room")
  base=out/paper/tasks/$room
  paper_test_rooms "$data" "$base/given" "$n"
  paper_test_rooms "$data" "$base/keep" "$n" 2
  for task in rearrange complete; do
    flag=--objects; src=$base/given
    [ "$task" = complete ] && flag=--keep && src=$base/keep
    for mode in raw guided; do
      g=none; [ "$mode" = guided ] && g=all
      out=$base/$task-$mode
      [ -f "$out/metrics.json" ] && continue
      # Each room its own seed (paper_per_room with seed 0: room k samples with seed k,
      # completion's seeds as before; until 2026-12-24 rearrangement used seed 1 for
      # every room, and the version-2 tables of docs/results.md were measured so).
      paper_per_room "$room-uncond" "$flag" "$src" "$out/rooms" 0 "$g"
      "$bin" eval --generated "$out/rooms" --reference "$data" --geometric-only --out "$out" > /dev/null
    done
  done
done
