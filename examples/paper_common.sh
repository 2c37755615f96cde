# Shared by the paper_*.sh scripts (sourced): the binary, the room list from the
# arguments (default: all three), and the reference data set of a room type (the
# default synthetic set, seed 0 — the shipped models' training data).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[1]}")/.."
bin=${HIERREL_BIN_OVERRIDE:-target/release/hierrel}
rooms=("$@")
# The paper's tables compare the networks, so they sample raw (--guidance none); run
# with GUIDANCE=all for the guided comparison (examples/paper_guidance.sh has both).
guidance=${GUIDANCE:-none}
[ ${#rooms[@]} -eq 0 ] && rooms=(bedroom livingroom diningroom)

# paper_data ROOM: prints the data folder, synthesising it on first use.
paper_data() {
  local data=out/paper/data/$1
  [ -f "$data/scenes.json" ] || "$bin" data synth --room "$1" --seed 0 --out "$data" > /dev/null
  echo "$data"
}
