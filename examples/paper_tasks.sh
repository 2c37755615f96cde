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
  rm -rf "$base/given" "$base/keep"
  .venv/bin/python - "$data/scenes.json" "$base" "$n" <<'PY'
import json, os, sys
s = json.load(open(sys.argv[1]))
for d in ("given", "keep"):
    os.makedirs(os.path.join(sys.argv[2], d))
for r in [r for r in s["scenes"] if r.get("split") == "test"][: int(sys.argv[3])]:
    doc = {**r, "format": "hierrel.scene", "version": 1}
    json.dump(doc, open(os.path.join(sys.argv[2], "given", r["id"] + ".json"), "w"))
    json.dump({**doc, "objects": r["objects"][:2]}, open(os.path.join(sys.argv[2], "keep", r["id"] + ".json"), "w"))
PY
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
