#!/usr/bin/env bash
# The paired check (docs/results.md, "What the ablations say"): the training losses of
# several models of one room type on the same noised batches, so a triplet model and
# its baseline can be compared on the very terms the triplet losses minimise.
#   examples/paired_check.sh MODEL_DIR MODEL_DIR...     (the first is the control)
# Each model is "trained" PAIRED_STEPS steps (default 300) with a learning rate of
# 1e-12 (the weights do not move), the same seed and batches, and every loss term
# switched on at the paper's weights (O2R 0.025, O2O 0.05, C2C 0.04, exact IoU, the
# alpha-bar_t weighting, DiffuScene's box-IoU term 0.5), so each term is evaluated for
# every model whatever it was trained with. Prints the mean of each term over the
# steps and its change against the first model. Runs in out/paired/<model name>/.
source "$(dirname "${BASH_SOURCE[0]}")/paper_common.sh"
steps=${PAIRED_STEPS:-300}
models=("$@")
[ ${#models[@]} -ge 2 ] || { echo "usage: examples/paired_check.sh CONTROL_MODEL_DIR MODEL_DIR..." >&2; exit 2; }
room=""
for m in "${models[@]}"; do
  [ -f "$m/config.toml" ] || { echo "$m: no config.toml (expected a model folder, as hierrel model pack writes)" >&2; exit 2; }
  r=$(config_room "$m/config.toml")
  [ -z "$room" ] && room=$r
  [ "$r" = "$room" ] || { echo "$m/config.toml: field 'data.room' is '$r', expected '$room' (the first model's)" >&2; exit 2; }
done
for m in "${models[@]}"; do
  name=$(basename "$m")
  run=out/paired/$name
  mkdir -p "$run"
  cfg=$run/check.toml
  {
    echo "name = \"paired-check-$name\""
    # The model's own [data] and [model] tables (its network and data), then ours.
    sed -n '/^\[data\]/,/^\[train\]/p' "$m/config.toml" | sed '$d'
    printf '[train]\nsteps = %s\nbatch = 64\nlr = 1e-12\nlr_final_ratio = 1.0\nwarmup_steps = 0\nseed = 1\n' "$steps"
    printf 'checkpoint_every = %s\nthreads = 1\ninit_from = "%s"\n\n' "$steps" "$(realpath "$m")"
    printf '[losses]\no2r = 0.025\no2o = 0.05\nc2c = 0.04\niou = "exact"\nalpha_bar_weight = true\ncollision = 0.5\n'
  } > "$cfg"
  rm -rf "$run/train"
  "$bin" train --config "$cfg" --out "$run/train" > "$run/train.txt"
done
.venv/bin/python - "${models[@]}" <<'PY'
import json, os, sys

terms = ["diffusion", "o2r", "o2o", "c2c", "collision"]
rows = []
for m in sys.argv[1:]:
    name = os.path.basename(os.path.normpath(m))
    log = [json.loads(l) for l in open(f"out/paired/{name}/train/log.jsonl") if l.strip()]
    rows.append((name, {t: sum(r[t] for r in log) / len(log) for t in terms}, len(log)))
print("| model | steps | " + " | ".join(terms) + " |")
print("|---|---:|" + "---:|" * len(terms))
control = rows[0][1]
for name, mean, n in rows:
    cells = []
    for t in terms:
        change = "" if mean is control or control[t] == 0 else f" ({100 * (mean[t] / control[t] - 1):+.1f} %)"
        cells.append(f"{mean[t]:.4f}{change}")
    print(f"| {name} | {n} | " + " | ".join(cells) + " |")
PY
