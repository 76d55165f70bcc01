#!/usr/bin/env bash
# The project's test command (README "Run the tests", and what .ci/run calls): installs the
# native libraries if needed, then runs every test of the workspace.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
scripts/setup.sh
cargo test --workspace --locked "$@"

# The robot build: edge-run without the simulator (no `mock-camera` feature), in its own
# target directory so the default build's binaries stay as they are.
robot_target=target/robot
cargo build -p runtime --no-default-features --locked --bin edge-run --target-dir "$robot_target"
if cargo tree -p runtime --no-default-features -e normal --locked | grep -qE 'voxel-sim|rayon'; then
  echo "test.sh: the robot build of runtime still depends on voxel-sim or rayon" >&2
  exit 1
fi
# `cargo test` built the exporter; a small model lets edge-run get as far as the camera.
target/debug/export --config rocket2-cpu-small --weights r2fix --out "$robot_target/model" >/dev/null
if out=$("$robot_target/debug/edge-run" --camera mock --goal configs/demo/goal.png \
    --goal-mask configs/demo/goal_mask.png --model "$robot_target/model" --max-steps 1 2>&1); then
  echo "test.sh: the robot edge-run accepted --camera mock" >&2
  exit 1
fi
grep -q "no mock camera" <<<"$out" || { echo "test.sh: unexpected robot edge-run error: $out" >&2; exit 1; }
echo "test.sh: robot build of edge-run (no simulator) ok"
