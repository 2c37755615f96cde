#!/usr/bin/env bash
# Scores shipped models (assets/models/<name>) the way docs/results.md reports them:
# raw sampling (DDIM-50, --guidance none), $PAPER_COUNT rooms (default 1000) per seed
# in $SEEDS (default "1 2 3"), against the model's training rooms (the default
# synthetic set, seed 0); floor-conditioned models on the held-out test floors,
# cycled. GUIDANCE=all scores the default sampling instead; FLOOR_CLAMP=false samples
# floor models without the floor-support clamp (folders named <model>-noclamp-...),
# WALL_SNAP=false without the wall snap (<model>-nosnap-...), FLOOR_SPLIT=train on the
# floors the model trained on instead of the test floors (<model>-trainfloors-...),
# AXIS_SNAP=0 without the axis snap (<model>-noaxis-...; AXIS_SNAP=D: yaws within D°).
#   examples/eval_shipped.sh bedroom-floor bedroom-floor-baseline
# A model may also be given as a folder (an older version checked out elsewhere).
# Writes out/ship/<model folder name>-<guidance>-s<seed>/{metrics.json,metrics.md,...} (kept when
# present: rerun to fill in what is missing) and prints one table.
source "$(dirname "${BASH_SOURCE[0]}")/paper_common.sh"
models=("${rooms[@]}")
n=${PAPER_COUNT:-1000}
seeds=(${SEEDS:-1 2 3})
clamp=${FLOOR_CLAMP:-true}
snap=${WALL_SNAP:-true}
split=${FLOOR_SPLIT:-test}
axis=${AXIS_SNAP:-2}
names=()
for model in "${models[@]}"; do
  [ -d "$model" ] || model=assets/models/$model
  card=$model/model.json
  [ -f "$card" ] || { echo "no model $card" >&2; exit 2; }
  name=$(basename "$model")
  room=$(.venv/bin/python -c "import json,sys; print(json.load(open(sys.argv[1]))['room_type'])" "$card")
  data=$(paper_data "$room")
  fl=(); ev=()
  if grep -q '"floor_conditioned": *true' "$card"; then
    fl=(--floor "$(paper_split_floors "$room" "$split")" --floor-clamp "$clamp" --wall-snap "$snap"); ev=(--floor-conditioned)
    [ "$split" = test ] || name=$name-${split}floors
    [ "$clamp" = true ] || name=$name-noclamp
    [ "$snap" = true ] || name=$name-nosnap
  fi
  fl+=(--axis-snap "$axis")
  case $axis in 2) ;; 0) name=$name-noaxis ;; *) name=$name-axis$axis ;; esac
  names+=("$name")
  for seed in "${seeds[@]}"; do
    paper_score "$model" "$seed" "out/ship/$name-$guidance-s$seed" "$data" "${fl[@]}" --guidance "$guidance" -- "${ev[@]}"
  done
done
.venv/bin/python examples/results_table.py $(for m in "${names[@]}"; do for s in "${seeds[@]}"; do echo "out/ship/$m-$guidance-s$s/metrics.json"; done; done)
