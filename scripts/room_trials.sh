#!/usr/bin/env bash
# Room trials through the deployed path (issue 12's mock-room evaluation): for each layout and
# each trial seed, `edge-run` with the exported ONNX policy, the robot-car action map and the
# mock car over the real protocol, the mock camera showing the car's room from start pose
# `voxel_sim::room::trial_start(seed)` (±0.3 m, ±20°; the room is never a training task of the
# zero-shot policy, and the room-tuned one never trained on these poses). A trial ends at the
# room's success rule (within 0.5 m of the ball, ball in view), at a collision (the car's
# footprint touching a wall, furniture or the box: a failure; the mock car would drive through)
# or after --max-steps.
#
#   scripts/room_trials.sh MODEL_DIR OUT.json [--trials N] [--max-steps N] [--greedy] [--label L]
#
# Writes OUT.json ({"policy", "label", "decoding", "max_steps", "layouts": {"easy": {"trials",
# "successes", "steps": [N or null per trial], "outcomes": ["success" | "hit the …" | "not at
# the ball"]}, "hard": …}}) and OUT.md, and prints the table.
# Decoding: sampled with the trial seed (as the IL evaluation), or --greedy. The mock car runs
# the default car config in real time (a step of a turn and a 0.1 m move takes about 1.3 s, the
# controllers' settling to 0.5 mm and 0.1°), so 24 trials of 80 steps take up to ~40 min;
# EDGE_RUN overrides the binary. The goal views are
# configs/demo/goal.png (easy) and configs/demo/hard/goal.png, made by
# `cargo run -p runtime --example mock_goal`.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
usage() { echo "usage: $0 MODEL_DIR OUT.json [--trials N] [--max-steps N] [--greedy] [--label L]" >&2; exit 2; }
[[ $# -ge 2 ]] || usage
model=$1 out=$2
shift 2
trials=12 max_steps=80 greedy=0 label=$(basename "$model")
while [[ $# -gt 0 ]]; do
  case $1 in
    --trials) trials=$2; shift 2 ;;
    --max-steps) max_steps=$2; shift 2 ;;
    --greedy) greedy=1; shift ;;
    --label) label=$2; shift 2 ;;
    *) echo "$0: unknown argument $1" >&2; usage ;;
  esac
done
[[ -f $model/manifest.json ]] || { echo "$0: $model/manifest.json: not an exported model (run export)" >&2; exit 1; }
[[ $trials =~ ^[1-9][0-9]*$ ]] || { echo "$0: --trials $trials: expected an integer >= 1" >&2; exit 1; }
[[ $max_steps =~ ^[1-9][0-9]*$ ]] || { echo "$0: --max-steps $max_steps: expected an integer >= 1" >&2; exit 1; }
edge=${EDGE_RUN:-target/release/edge-run}
[[ -x $edge ]] || { echo "$0: $edge not built (cargo build --release -p runtime --bin edge-run)" >&2; exit 1; }

declare -A goal=([easy]=configs/demo [hard]=configs/demo/hard)
json_layouts=()
md="| layout | trials | successes | steps to success |\n|---|---|---|---|\n"
for layout in easy hard; do
  steps=() outcomes=() ok=0
  for ((s = 1; s <= trials; s++)); do
    dec=(--seed "$s")
    [[ $greedy == 1 ]] && dec=()
    log=$(mktemp)
    if ! "$edge" --camera "mock:$layout:start=$s" --bridge mock \
        --goal "${goal[$layout]}/goal.png" --goal-mask "${goal[$layout]}/goal_mask.png" \
        --interaction approach --model "$model" --max-steps "$max_steps" --no-deadline \
        "${dec[@]}" >"$log" 2>"$log.err"; then
      echo "$0: edge-run failed on $layout trial $s:" >&2
      cat "$log.err" >&2
      exit 1
    fi
    line=$(grep '^room: ' "$log" || true)
    rm -f "$log" "$log.err"
    if [[ $line =~ ^room:\ success\ after\ ([0-9]+)\ steps? ]]; then
      steps+=("${BASH_REMATCH[1]}")
      outcomes+=('"success"')
      ok=$((ok + 1))
      echo "$layout trial $s: success after ${BASH_REMATCH[1]} steps"
    elif [[ $line =~ ^room:\ hit\ the\ (.*)\ after\ ([0-9]+)\ steps? ]]; then
      steps+=(null)
      outcomes+=("\"hit the ${BASH_REMATCH[1]}\"")
      echo "$layout trial $s: hit the ${BASH_REMATCH[1]} after ${BASH_REMATCH[2]} steps"
    elif [[ $line == "room: not at the ball" ]]; then
      steps+=(null)
      outcomes+=('"not at the ball"')
      echo "$layout trial $s: not at the ball ($max_steps steps)"
    else
      echo "$0: $layout trial $s: no room line in edge-run's output" >&2
      exit 1
    fi
  done
  json_layouts+=("\"$layout\": {\"trials\": $trials, \"successes\": $ok, \"steps\": [$(IFS=,; echo "${steps[*]}")], \"outcomes\": [$(IFS=,; echo "${outcomes[*]}")]}")
  won=$(printf '%s\n' "${steps[@]}" | grep -v null | paste -sd, - || true)
  md+="| $layout | $trials | $ok/$trials | ${won:-—} |\n"
done
decoding=$([[ $greedy == 1 ]] && echo greedy || echo "sampled (seed = trial)")
tmp=$out.tmp
printf '{"policy": "%s", "label": "%s", "decoding": "%s", "max_steps": %s, "layouts": {%s}}\n' \
  "$model" "$label" "$decoding" "$max_steps" "$(IFS=,; echo "${json_layouts[*]}")" >"$tmp"
mv "$tmp" "$out"
printf "%b" "$md" >"${out%.json}.md.tmp" && mv "${out%.json}.md.tmp" "${out%.json}.md"
printf "%b" "$md"
echo "wrote $out and ${out%.json}.md"
