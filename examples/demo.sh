#!/usr/bin/env bash
# The main job on the shipped models: generate rooms of each type with the trained
# layout diffusion models (unconditional, and floor-conditioned on held-out floor
# plans), show them (top-down views, contact sheets), furnish them with library
# meshes (glTF), and end with a .blend and Blender renders of the generated rooms.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
bin=target/release/hierrel
py=.venv/bin/python
out=${DEMO_OUT:-out/demo}
n=${DEMO_COUNT:-10}
rm -rf "$out"
for room in bedroom livingroom diningroom; do
  "$bin" generate --overwrite --room "$room" --count "$n" --seed 2026 --out "$out/$room"
  # Floor plans the model never saw: test rooms of a fresh synthetic set.
  "$bin" data synth --room "$room" --count 20 --seed 777 --out "$out/floors/$room" > /dev/null
  "$bin" generate --overwrite --room "$room" --floor "$out/floors/$room" --count "$n" --seed 2026 --out "$out/$room-floor"
  for kind in "$room" "$room-floor"; do
    "$bin" export "$out/$kind" --all --library assets/library --out "$out/glb/$kind" > /dev/null
    cp "$out/$kind/sheet.png" "$out/$kind-sheet.png"
  done
done
"$py" examples/make_blend.py "$out/glb/bedroom" "$out/rooms.blend"
"$py" blender_addon/render_farm.py --scenes "$out/bedroom" --out "$out/blender" --glb "$out/glb/bedroom"
echo
echo "demo: generated rooms in $out/<room>[-floor]/ (scene JSON + PNG), glTF in $out/glb/, $out/rooms.blend,"
echo "Blender renders in $out/blender/{fid,view}/; look at the contact sheets:"
ls -1 "$out"/*-sheet.png
