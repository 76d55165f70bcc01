#!/usr/bin/env bash
# The project's main job on the default embedded configuration (README "Run it"):
# `edge-run` with the small CPU preset exported from the fixtures' deterministic weights
# (no trained policy ships yet), the mock camera (the mock car's room, seen from the mock
# car's odometry pose: a closed loop) and the mock car. Records the run to
# target/demo/run.mcap (open it in Foxglove). Extra arguments go to edge-run.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
scripts/setup.sh
cargo build --release --locked -p export --bin export -p runtime --bin edge-run
model=target/demo/rocket2-cpu-small
if [[ ! -f "$model/manifest.json" ]]; then
  target/release/export --config rocket2-cpu-small --weights r2fix --out "$model"
fi
rm -f target/demo/run.mcap
exec target/release/edge-run --camera mock --bridge mock \
  --goal configs/demo/goal.png --goal-mask configs/demo/goal_mask.png \
  --interaction approach --model "$model" --max-steps 20 --hz 2 \
  --record target/demo/run.mcap "$@"
