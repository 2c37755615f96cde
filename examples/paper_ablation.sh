#!/usr/bin/env bash
# The paper's ablations on our data, end to end (train → generate 1000 → eval):
#   examples/paper_ablation.sh losses ROOM   # none / O2R / O2O / C2C / all  (Table: loss ablation)
#   examples/paper_ablation.sh o2o ROOM      # 2nn / dt / wdt / point-links (Table: O2O triangulation)
#   examples/paper_ablation.sh form ROOM     # IoU / MSE / pairwise         (Table: IoU vs MSE vs pairwise;
#                                            # every arm with iou = "exact": MSE is then the limit of sharp renders)
#   examples/paper_ablation.sh align ROOM    # translation / rotation / none alignment (Table: invariance)
# Every variant trains with the base configuration BASE (default
# examples/configs/ROOM-pretrain.toml: 4000 steps from scratch, no weight EMA; the
# version-3 protocol is BASE=examples/ablation/bedroom-finetune.toml, a continuation
# of the shipped baseline) and changes only its [losses] / [triplets]: the base's other
# [losses] keys (the box-IoU term, the alpha-bar_t weighting) stay in every variant,
# and a relative train.init_from is resolved against the base's folder. STEPS=N
# overrides the step count. Runs resume when rerun. Each variant is scored with the
# seeds in SEEDS (default "1"). Results: out/paper/<kind>/<base name>/<variant>/run and
# out/paper/<kind>/<base name>/<variant>-s<seed>/metrics.* (results_table.py --seeds
# makes one row of each variant). PAPER_DRY=1 only writes and checks the
# configurations. With the default base, losses/none is the ROOM-pretrain run itself
# (training is deterministic), so VARIANTS="o2r o2o c2c all" completes the table with that.
kind=$1
room=$2
source "$(dirname "${BASH_SOURCE[0]}")/paper_common.sh"
n=${PAPER_COUNT:-1000}
base=${BASE:-examples/configs/$room-pretrain.toml}
seeds=(${SEEDS:-1})
[ -f "$base" ] || { echo "no base configuration $base" >&2; exit 2; }
base_room=$(config_room "$base")
[ "$base_room" = "$room" ] || { echo "$base: field 'data.room' is '$base_room', expected '$room' (the ablation's room)" >&2; exit 2; }
root=out/paper/$kind/$(basename "$base" .toml)
# The base's [losses] keys other than the ones a variant sets, kept in every variant.
extra=$(sed -n '/^\[losses\]/,/^\[/p' "$base" | grep -Ev '^\[|^(o2r|o2o|c2c|iou|form|res|align_[a-z]+) *=|^#|^ *$' || true)
# A relative init_from names a folder relative to the base's; the variants live elsewhere.
init=$(sed -n 's/^init_from = "\(.*\)"/\1/p' "$base" | head -1)
[ -n "$init" ] && case $init in /*) ;; *) init=$(realpath -m "$(dirname "$base")/$init") ;; esac
[ -n "${PAPER_DRY:-}" ] || data=$(paper_data "$room")
losses() { printf '[losses]\no2r = %s\no2o = %s\nc2c = %s\niou = "exact"\n%s\n' "$1" "$2" "$3" "${4:-}"; [ -z "$extra" ] || printf '%s\n' "$extra"; }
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
  dir=$root/$v
  mkdir -p "$dir"
  cfg=$dir/config.toml
  # The base config up to its [losses] table, with its name, init_from and
  # (optionally) steps replaced.
  sed -n '/^\[losses\]/q;p' "$base" | sed "s/^name = .*/name = \"$name\"/" > "$cfg"
  [ -n "$init" ] && sed -i "s|^init_from = .*|init_from = \"$init\"|" "$cfg"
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
    form/mse) losses 0.025 0.05 0.04 'form = "mse"' ;;
    form/pairwise) losses 0.025 0.05 0.04 'form = "pairwise"' ;;
    align/rotation) losses 0.025 0.05 0.04 'align_rotation = true' ;;
    align/none) losses 0.025 0.05 0.04 'align_translation = false' ;;
  esac >> "$cfg"
  if [ -n "${PAPER_DRY:-}" ]; then "$bin" train --config "$cfg" --check; continue; fi
  # The data path of the base config is the generator: same rooms for every variant.
  "$bin" train --config "$cfg" --out "$dir/run" --resume
  for seed in "${seeds[@]}"; do
    paper_score "$dir/run" "$seed" "$root/$v-s$seed" "$data" --guidance "$guidance" --eta 1
  done
done
