#!/usr/bin/env bash
# The imitation pipeline end to end (docs/TRAINING.md): synth → expert → il → export → eval →
# edge-run. Sized for this 2-core box: about an hour in all. Scratch goes to $WORK (not
# committed). Usage: scripts/il_pipeline.sh [WORK_DIR]
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
W=${1:-/work/scratch}
RT=target/release/rocket-train
cargo build --release --locked -p train --bin rocket-train -p export --bin export -p runtime --bin edge-run
# 1. Tasks: a training store and a held-out store from another seed.
$RT synth --count 20000 --seed 101 --out "$W/tasks-train" --quiet
$RT synth --count 3000 --seed 202 --out "$W/tasks-eval" --quiet
# 2. Demonstrations: the expert with 3% perturbation bursts, 64×64 frames.
$RT expert --tasks "$W/tasks-train" --episodes 3000 --out "$W/demos-train" --size 64 \
  --epsilon 0.03 --burst 4 --seed 7 --report "$W/expert-train.json" --quiet
# 3. Imitation pre-training of rocket2-tiny (checkpoints every 250 steps; --resume continues).
$RT il --data "$W/demos-train" --config rocket2-tiny --out "$W/run-il" --steps 3000 \
  --batch 16 --seq-len 32 --lr 3e-4 --warmup 200 --val-every 250 --checkpoint-every 250 \
  --val-windows 128 --seed 1 --quiet
# 4. Export the checkpoint as the deployed artefact.
target/release/export --config rocket2-tiny --weights "$W/run-il/checkpoint.safetensors" --out "$W/run-il/onnx"
# 5. Evaluate on held-out tasks: random, the expert, the IL policy through the exported graphs.
for p in random expert "$W/run-il/onnx"; do
  name=$(basename "$p")
  $RT eval --policy "$p" --tasks "$W/tasks-eval" --episodes 300 --report "$W/eval/$name.json" --quiet
done
# 6. The same artefact in edge-run (mock camera, mock car).
target/release/edge-run --camera mock --goal configs/demo/goal.png --goal-mask configs/demo/goal_mask.png \
  --model "$W/run-il/onnx" --max-steps 20 --no-deadline
