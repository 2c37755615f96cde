#!/usr/bin/env bash
# One `hierrel generate` of one bedroom (process start, model card + safetensors load,
# DDIM-50, settle, no render), two binaries interleaved, N rounds; prints medians.
#   bench/load_generate.sh OLD_BIN NEW_BIN [N]
set -euo pipefail
old=$1; new=$2; n=${3:-15}
tmp=$(mktemp -d)
for i in $(seq "$n"); do
  for which in old new; do
    bin=${!which}
    s=$(date +%s.%N)
    OMP_NUM_THREADS=1 "$bin" generate --room bedroom --count 1 --seed "$i" --no-render --overwrite --out "$tmp/$which" > /dev/null
    e=$(date +%s.%N)
    echo "$which $(echo "$e - $s" | bc)"
  done
done | python3 -c "
import sys, statistics as st
t = {}
for line in sys.stdin:
    k, v = line.split(); t.setdefault(k, []).append(float(v))
o, n = st.median(t['old']), st.median(t['new'])
print(f'old median {o*1000:.0f} ms, new median {n*1000:.0f} ms, new/old {n/o:.3f} ({len(t[\"old\"])} rounds)')"
rm -rf "$tmp"
