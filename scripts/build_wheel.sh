#!/usr/bin/env bash
# Builds the one installable package, dist/hierrel-<version>-cp311-abi3-<platform>.whl:
# the maturin wheel (the _hierrel extension, python/hierrel, the `hierrel` console
# script) plus the engine at hierrel/bin/hierrel (stripped, rpath
# $ORIGIN/../../torch/lib: the torch==2.13.0 wheel's libtorch beside it in
# site-packages), the shipped models (hierrel/assets/models/) and the FID backbone
# (hierrel/share/hierrel/efficientnet-lite0.npz). See scripts/bundle_wheel.py.
#
#   scripts/build_wheel.sh [OUT_DIR]      (default: dist/; `make wheel`)
#
# Needs `make setup` (.venv with maturin and patchelf, the backbone) and
# `make build` (target/release/hierrel; $HIERREL_ENGINE names another engine).
# The maturin build reuses cargo's target/ (a `make py-install` tree: seconds).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="${VENV:-$root/.venv}"
py="$venv/bin/python"
engine="${HIERREL_ENGINE:-$root/target/release/hierrel}"
backbone="$venv/share/hierrel/efficientnet-lite0.npz"
out="${1:-$root/dist}"
mkdir -p "$out"
out="$(cd "$out" && pwd)"

die() { echo "build_wheel: $*" >&2; exit 1; }
[ -x "$py" ] && [ -x "$venv/bin/maturin" ] || die "$venv has no python/maturin: run make setup"
[ -x "$venv/bin/patchelf" ] || command -v patchelf >/dev/null || die "patchelf is missing: run make setup (requirements.txt)"
[ -x "$engine" ] || die "$engine is missing: run make build"
[ -f "$backbone" ] || die "$backbone is missing: run make setup"
stale="$(find "$root/rust" -name '*.rs' -newer "$engine" -print -quit)"
[ -z "$stale" ] || echo "build_wheel: warning: $stale is newer than $engine (make build first to bundle it)" >&2

tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
export PATH="$venv/bin:$PATH"
(cd "$root" && maturin build --release --quiet -m rust/hierrel-py/Cargo.toml -i "$py" -o "$tmp")
shopt -s nullglob
wheels=("$tmp"/hierrel-*.whl)
[ "${#wheels[@]}" -eq 1 ] || die "maturin made ${#wheels[@]} wheels in $tmp, expected 1"
"$py" "$root/scripts/bundle_wheel.py" "${wheels[0]}" \
  --binary "$engine" --models "$root/assets/models" --backbone "$backbone" --out "$out"
