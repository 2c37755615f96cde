#!/usr/bin/env bash
# The paper's ablations on our data, end to end (train → generate 1000 → eval):
#   examples/paper_ablation.sh losses ROOM   # none / O2R / O2O / C2C / all  (Table: loss ablation)
#   examples/paper_ablation.sh o2o ROOM      # 2nn / dt / wdt / point-links (Table: O2O triangulation)
#   examples/paper_ablation.sh form ROOM     # IoU / MSE / pairwise         (Table: IoU vs MSE vs pairwise)
#   examples/paper_ablation.sh align ROOM    # translation / rotation / none alignment (Table: invariance)
# Every variant trains from scratch with examples/configs/ROOM-pretrain.toml (same
# data, 4000 steps, optimiser, no weight EMA) and changes only its [losses] /
# [triplets]; STEPS=N overrides the step count. Runs resume when rerun. Results:
# out/paper/<kind>/<variant>/metrics.*  PAPER_DRY=1 only writes and checks the
# configurations. losses/none is the ROOM-pretrain run itself (training is
# deterministic), so VARIANTS="o2r o2o c2c all" completes the table with that.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
bin=target/release/hierrel
kind=$1
room=$2
n=${PAPER_COUNT:-1000}
base=examples/configs/$room-pretrain.toml
data=out/paper/data/$room
[ -n "${PAPER_DRY:-}" ] || [ -f "$data/scenes.json" ] || "$bin" data synth --room "$room" --seed 0 --out "$data"
losses() { printf '[losses]\no2r = %s\no2o = %s\nc2c = %s\niou = "exact"\n%s\n' "$1" "$2" "$3" "${4:-}"; }
case $kind in
  losses) variants=(none o2r o2o c2c all) ;;
  o2o) variants=(2nn dt wdt point-links) ;;
  form) variants=(iou mse pairwise) ;;
  align) variants=(translation rotation none) ;;
  *) echo "unknown ablation '$kind': expected losses, o2o, form or align" >&2; exit 2 ;;
esac
# VARIANTS="o2r o2o" runs only those (e.g. when none/all are the shipped models).
[ -n "${VARIANTS:-}" ] && read -r -a variants <<< "$VARIANTS"
for v in "${variants[@]}"; do
  name=$room-$kind-$v
  dir=out/paper/$kind/$v-$room
  mkdir -p "$dir"
  cfg=$dir/config.toml
  # The base config up to its [losses] table, with its name and (optionally) steps replaced.
  sed -n '/^\[losses\]/q;p' "$base" | sed "s/^name = .*/name = \"$name\"/" > "$cfg"
  [ -n "${STEPS:-}" ] && sed -i "s/^steps = .*/steps = $STEPS/" "$cfg"
  case $kind/$v in
    losses/none) losses 0 0 0 ;;
    losses/o2r) losses 0.025 0 0 ;;
    losses/o2o) losses 0 0.05 0 ;;
    losses/c2c) losses 0 0 0.04 ;;
    losses/all|form/iou|align/translation) losses 0.025 0.05 0.04 ;;
    o2o/*) losses 0.025 0.05 0.04
      case $v in 2nn) m=two-nearest ;; dt) m=delaunay ;; wdt) m=weighted-delaunay ;; *) m=$v ;; esac
      printf '\n[triplets]\no2o = "%s"\n' "$m" ;;
    form/mse) losses 0.025 0.05 0.04 'form = "mse"
res = 64' ;;
    form/pairwise) losses 0.025 0.05 0.04 'form = "pairwise"' ;;
    align/rotation) losses 0.025 0.05 0.04 'align_rotation = true' ;;
    align/none) losses 0.025 0.05 0.04 'align_translation = false' ;;
  esac >> "$cfg"
  if [ -n "${PAPER_DRY:-}" ]; then "$bin" train --config "$cfg" --check; continue; fi
  # The data path of the base config is the generator: same rooms for every variant.
  "$bin" train --config "$cfg" --out "$dir/run" --resume
  rm -rf "$dir/rooms"
  "$bin" generate --overwrite --guidance "$guidance" --model "$dir/run" --count "$n" --seed 1 --eta 1 --no-render --out "$dir/rooms"
  "$bin" eval --generated "$dir/rooms" --reference "$data" --out "$dir"
done
