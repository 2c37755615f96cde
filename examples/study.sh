#!/usr/bin/env bash
# Quality per CPU-hour (issue 15, docs/results.md "Quality per CPU-hour"): trains the
# study runs of examples/study/*.toml and scores every kept snapshot with raw
# sampling (DDIM-50, no guidance, 1000 rooms) against the training data.
#   examples/study.sh train NAME...   train (resumes out/study/NAME, or the committed
#                                     runs/NAME state on a fresh clone)
#   examples/study.sh eval NAME...    score the snapshots not yet scored (a floor-
#                                     conditioned run on the held-out test floors)
#   examples/study.sh probe NAME...   the quick look at snapshot $STEP (default 0002000) of a
#                                     floor run: 300 raw rooms of seed 7 on the test floors,
#                                     geometric scores and wall gaps into runs/NAME/probe/
#   examples/study.sh save NAME...    copy the resumable state into runs/NAME (commit it:
#                                     the compact checkpoint, ~15-20 MB, replaces the last)
#   examples/study.sh curves NAME...  plots and table into docs/study/
# Seeds from $SEEDS (default "1"), rooms from $STUDY_COUNT (default 1000); eval scores only
# the snapshots whose steps $SNAPSHOTS lists (e.g. "10000"; default: every snapshot).
source "$(dirname "${BASH_SOURCE[0]}")/paper_common.sh"
what=$1; shift
names=("$@")
seeds=(${SEEDS:-1})
n=${STUDY_COUNT:-1000}
for name in "${names[@]}"; do
  cfg=examples/study/$name.toml
  run=out/study/$name
  [ -f "$cfg" ] || { echo "no study configuration $cfg" >&2; exit 2; }
  case $what in
    train)
      if [ ! -f "$run/checkpoint/model.json" ] && [ -f "runs/$name/checkpoint/model.json" ]; then
        mkdir -p "$run" && cp -r "runs/$name/." "$run/"
        gunzip -f "$run/log.jsonl.gz"
      fi
      train=("$bin" train --config "$cfg" --out "$run")
      [ -f "$run/checkpoint/model.json" ] && train+=(--resume)
      # One run: the trainer replaces this shell, so a signal sent to the script (a lane
      # stopping a run at a snapshot) reaches the training itself, not only its parent.
      [ ${#names[@]} -eq 1 ] && exec "${train[@]}"
      "${train[@]}"
      ;;
    eval)
      data=$(paper_data "$(config_room "$cfg")")
      # A floor-conditioned run is scored on the held-out test floors (cycled), as
      # examples/eval_shipped.sh scores the shipped floor models.
      fl=(); ev=()
      if grep -q '^floor_conditioned = true' "$cfg"; then
        fl=(--floor "$(paper_test_floors "$(config_room "$cfg")")"); ev=(--floor-conditioned)
      fi
      for snap in "$run"/snapshots/step-*; do
        [ -f "$snap/model.json" ] || continue
        if [ -n "${SNAPSHOTS:-}" ]; then
          step=$((10#${snap##*/step-}))
          [[ " $SNAPSHOTS " == *" $step "* ]] || continue
        fi
        for seed in "${seeds[@]}"; do
          dir=$run/eval/$(basename "$snap")/s$seed
          [ -f "$dir/metrics.json" ] && continue
          paper_score "$snap" "$seed" "$dir" "$data" "${fl[@]}" --guidance none -- "${ev[@]}"
          echo "$name $(basename "$snap") seed $seed: $(head -c 300 "$dir/metrics.md" | tr '\n' ' ')"
        done
      done
      ;;
    probe)
      room=$(config_room "$cfg"); step=${STEP:-0002000}
      data=$(paper_data "$room"); rooms=out/probe/$name-$step; dest=runs/$name/probe/step-$step-s7-300
      rm -rf "$rooms" && mkdir -p "runs/$name/probe"
      "$bin" generate --overwrite --model "$run/snapshots/step-$step" --count 300 --seed 7 --no-render \
        --floor "$(paper_test_floors "$room")" --guidance none --out "$rooms" | tail -1
      "$bin" eval --generated "$rooms" --reference "$data" --floor-conditioned --geometric-only --out "$rooms-eval" > /dev/null
      cp "$rooms-eval/metrics.json" "$dest-geometric.json"
      .venv/bin/python examples/wall_gaps.py "$data/scenes.json" "$rooms" | tee "$dest-wallgaps.txt"
      ;;
    save)
      dest=runs/$name
      rm -rf "$dest.new" && mkdir -p "$dest.new/eval"
      cp -r "$run/checkpoint" "$run/config.toml" "$dest.new/"
      gzip -c "$run/log.jsonl" > "$dest.new/log.jsonl.gz"
      [ -f "$run/loss.png" ] && cp "$run/loss.png" "$dest.new/"
      [ -f "$run/validation.jsonl" ] && cp "$run/validation.jsonl" "$dest.new/"
      [ -f "$run/heldout.png" ] && cp "$run/heldout.png" "$dest.new/"
      # A run not yet scored has no eval/ folder (find would fail the pipeline).
      { [ -d "$run/eval" ] && (cd "$run" && find eval -name metrics.json) || true; } | while read -r m; do
        mkdir -p "$dest.new/$(dirname "$m")" && cp "$run/$m" "$dest.new/$m"
      done
      # Scores kept beside the run's own (geometric-only seeds, default-sampling scores, probes) stay.
      for kept in geometric default probe; do
        [ -d "$dest/$kept" ] && cp -r "$dest/$kept" "$dest.new/"
      done
      rm -rf "$dest" && mv "$dest.new" "$dest"
      du -sh "$dest"
      ;;
    curves) ;;
    *) echo "usage: examples/study.sh train|eval|probe|save|curves NAME..." >&2; exit 2 ;;
  esac
done
if [ "$what" = curves ]; then
  "$bin" model curves "${names[@]/#/out/study/}" --out docs/study
fi
