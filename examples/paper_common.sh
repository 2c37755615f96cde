# Shared by the paper_*.sh scripts (sourced): the binary, the room list from the
# arguments (default: all three), and the reference data set of a room type (the
# default synthetic set, seed 0 — the shipped models' training data).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[1]}")/.."
bin=${HIERREL_BIN_OVERRIDE:-target/release/hierrel}
rooms=("$@")
# The paper's tables compare the networks, so they sample raw (--guidance none); run
# with GUIDANCE=all for the guided comparison (examples/paper_guidance.sh has both).
guidance=${GUIDANCE:-none}
[ ${#rooms[@]} -eq 0 ] && rooms=(bedroom livingroom diningroom)

# paper_data ROOM: prints the data folder, synthesising it on first use.
paper_data() {
  local data=out/paper/data/$1
  [ -f "$data/scenes.json" ] || "$bin" data synth --room "$1" --seed 0 --out "$data" > /dev/null
  echo "$data"
}

# paper_split_floors ROOM SPLIT: prints the folder of the SPLIT split (test, train) of
# ROOM's data set as its own scene set, writing it on first use.
paper_split_floors() {
  local data floors=out/paper/data/$1-$2
  data=$(paper_data "$1")
  if [ ! -f "$floors/scenes.json" ]; then
    .venv/bin/python - "$data/scenes.json" "$floors/scenes.json" "$2" <<'PY'
import json, os, sys
s = json.load(open(sys.argv[1]))
s["scenes"] = [r for r in s["scenes"] if r.get("split") == sys.argv[3]]
if not s["scenes"]:
    sys.exit(f"{sys.argv[1]}: no scene has field 'split' = '{sys.argv[3]}' (expected test or train)")
os.makedirs(os.path.dirname(sys.argv[2]), exist_ok=True)
json.dump(s, open(sys.argv[2], "w"))
PY
  fi
  echo "$floors"
}

# paper_test_floors ROOM: the held-out floors (the test split), which the models never saw.
paper_test_floors() { paper_split_floors "$1" test; }

# paper_test_rooms DATA DIR N [KEEP]: the first N test-split rooms of DATA, one scene file
# each, into DIR (replaced); with KEEP, each with only its first KEEP objects (completion).
paper_test_rooms() {
  rm -rf "$2"
  .venv/bin/python - "$1/scenes.json" "$2" "$3" "${4:-}" <<'PY'
import json, os, sys
s = json.load(open(sys.argv[1]))
os.makedirs(sys.argv[2])
keep = int(sys.argv[4]) if sys.argv[4] else None
for r in [r for r in s["scenes"] if r.get("split") == "test"][: int(sys.argv[3])]:
    doc = {**r, "format": "hierrel.scene", "version": 1}
    if keep is not None:
        doc["objects"] = r["objects"][:keep]
    json.dump(doc, open(os.path.join(sys.argv[2], r["id"] + ".json"), "w"))
PY
}

# config_room FILE: prints the room type (`data.room`) of a training configuration.
config_room() { sed -n 's/^room = "\(.*\)"/\1/p' "$1" | head -1; }

# paper_score MODEL SEED OUT DATA [GENERATE ARGS...] [-- EVAL ARGS...]: $n rooms of
# MODEL with SEED scored against DATA into OUT (metrics.json, sheets); the rooms are
# removed afterwards. Kept when OUT/metrics.json exists: rerun to fill in what is missing.
paper_score() {
  local model=$1 seed=$2 out=$3 data=$4 gen=() ev=()
  shift 4
  while [ $# -gt 0 ] && [ "$1" != -- ]; do gen+=("$1"); shift; done
  [ $# -gt 0 ] && shift
  ev=("$@")
  [ -f "$out/metrics.json" ] && return 0
  rm -rf "$out/rooms"
  "$bin" generate --overwrite --model "$model" --count "$n" --seed "$seed" --no-render "${gen[@]}" --out "$out/rooms" | tail -1
  "$bin" eval --generated "$out/rooms" --reference "$data" "${ev[@]}" --out "$out" > /dev/null
  rm -rf "$out/rooms"
}

# paper_per_room MODEL FLAG SRC OUT SEED GUIDANCE: a per-room task run: every scene file
# of SRC given to MODEL with FLAG (--objects: rearrangement, --keep: completion), one
# `generate --count 1` each, the room written to OUT/<id>.json. Room K (from 1) samples
# with --seed SEED*100000+K, so no two rooms share their starting noise (SEED 0: K
# itself; one --seed for every room gave all rooms of a set the same noise).
paper_per_room() {
  local model=$1 flag=$2 src=$3 out=$4 seed=$5 g=$6 f id k=0
  rm -rf "$out"
  mkdir -p "$out"
  for f in "$src"/*.json; do
    id=$(basename "$f" .json)
    k=$((k + 1))
    "$bin" generate --overwrite --guidance "$g" --model "$model" "$flag" "$f" --count 1 --seed $((seed * 100000 + k)) --no-render --out "$out/.tmp" > /dev/null
    find "$out/.tmp" -name '*.json' ! -name settle.json -exec mv {} "$out/$id.json" \;
    rm -rf "$out/.tmp"
  done
}
