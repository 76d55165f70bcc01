#!/usr/bin/env bash
# The project's main job on the default embedded configuration (README "Run it"): the shipped
# policy (deploy/policy/, the room-tuned rocket2-tiny-96, float16) exported to ONNX, `edge-run`
# with the mock camera (the mock car's room, easy layout, seen from the mock car's odometry
# pose: a closed loop) and the mock car over the real protocol, until the car is at the ball
# or 100 steps. Prints `room: success after N steps` or `room: not at the ball`. Records the
# run to target/demo/run.mcap (open it in Foxglove). Extra arguments go to edge-run (any flag
# the script does not set, e.g. `--temperature 0.8`). DEMO_SEED=N samples with seed N (default
# 1); DEMO_LAYOUT=hard runs the hard layout (the ball behind the box) with its goal photo;
# DEMO_POLICY=fixture runs the untrained small CPU preset with the fixtures' weights.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
scripts/setup.sh
cargo build --release --locked -p export --bin export -p runtime --bin edge-run
policy=deploy/policy/rocket2-tiny-96-room.safetensors
if [[ ${DEMO_POLICY:-shipped} == fixture ]]; then
  model=target/demo/rocket2-cpu-small
  [[ -f $model/manifest.json ]] ||
    target/release/export --config rocket2-cpu-small --weights r2fix --out "$model"
  decode=()
else
  model=target/demo/room-policy
  if [[ ! -f $model/manifest.json || $policy -nt $model/manifest.json ]]; then
    target/release/export --config rocket2-tiny-96 --weights "$policy" --out "$model"
  fi
  # The decoding the shipped policy was evaluated with (deploy/policy/README.md); a later
  # --seed among the extra arguments is refused by edge-run, so pass DEMO_SEED instead.
  decode=(--seed "${DEMO_SEED:-1}")
fi
case ${DEMO_LAYOUT:-easy} in
  easy) goal=configs/demo ;;
  hard) goal=configs/demo/hard ;;
  *) echo "$0: DEMO_LAYOUT=${DEMO_LAYOUT}: expected easy or hard" >&2; exit 2 ;;
esac
rm -f target/demo/run.mcap
exec target/release/edge-run --camera "mock:${DEMO_LAYOUT:-easy}" --bridge mock \
  --goal "$goal/goal.png" --goal-mask "$goal/goal_mask.png" \
  --interaction approach --model "$model" --max-steps 100 --hz 2 \
  "${decode[@]}" --record target/demo/run.mcap "$@"
