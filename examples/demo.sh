#!/usr/bin/env bash
# The main job on the shipped defaults: generate a few rooms of each type and show
# them as top-down renders (FID protocol and human view) plus a contact sheet.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
bin=target/release/hierrel
out=${DEMO_OUT:-out/demo}
n=${DEMO_COUNT:-10}
rm -rf "$out"
for room in bedroom livingroom diningroom; do
  "$bin" data synth --room "$room" --count "$n" --seed 2026 --out "$out/$room"
  "$bin" render topdown "$out/$room" --style fid --out "$out/$room/fid"
  "$bin" render topdown "$out/$room" --style view --size 420 --out "$out/$room/view" --sheet "$out/$room-sheet.png"
  "$bin" export "$out/$room" --all --library assets/library --out "$out/$room/glb"
done
echo
echo "demo: rooms in $out/<room>/scenes.json, glTF rooms in $out/<room>/glb/; look at the contact sheets:"
ls -1 "$out"/*-sheet.png
