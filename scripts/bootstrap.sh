#!/usr/bin/env bash
# Creates the project virtualenv (.venv) with torch, bpy, numpy, scipy and pytest.
# Idempotent and offline-safe: once .venv/.stamp matches requirements.txt nothing is
# downloaded again.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="$root/.venv"
req="$root/requirements.txt"
want="$(sha256sum "$req" | cut -d' ' -f1)"
backbone="$venv/share/hierrel/efficientnet-lite0.npz"
if [ -f "$venv/.stamp" ] && [ "$(cat "$venv/.stamp")" = "$want" ] && [ -x "$venv/bin/python" ]; then
  [ -f "$backbone" ] || "$venv/bin/python" "$root/scripts/convert_backbone.py" "$backbone"
  exit 0
fi
py="${PYTHON:-python3}"
if [ ! -x "$venv/bin/python" ]; then
  echo "bootstrap: creating $venv with $($py --version)"
  "$py" -m venv "$venv"
fi
echo "bootstrap: installing $(grep -v '^#' "$req" | tr '\n' ' ')"
"$venv/bin/python" -m pip install --quiet --upgrade pip
"$venv/bin/python" -m pip install --quiet -r "$req"
"$venv/bin/python" -c "import torch, numpy; print('bootstrap: torch', torch.__version__, 'numpy', numpy.__version__)"
"$venv/bin/python" "$root/scripts/convert_backbone.py" "$backbone"
echo "$want" > "$venv/.stamp"
