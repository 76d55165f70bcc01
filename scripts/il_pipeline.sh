#!/usr/bin/env bash
# The imitation pipeline end to end (docs/TRAINING.md): synth → expert → il → export → eval →
# edge-run. Sized for this 2-core box: about 1.5 hours in all. Scratch goes to $WORK (not
# committed). Usage: scripts/il_pipeline.sh [WORK_DIR]
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
W=${1:-/work/scratch}
RT=target/release/rocket-train
cargo build --release --locked -p train --bin rocket-train -p export --bin export -p runtime --bin edge-run
# 1. Tasks: a training store and a held-out store from another seed.
$RT synth --count 20000 --seed 101 --out "$W/tasks-train" --quiet
$RT synth --count 4500 --seed 202 --out "$W/tasks-heldout" --quiet
# 2. Demonstrations: the expert with observable search and 3% perturbation bursts, 64×64.
$RT expert --tasks "$W/tasks-train" --episodes 3000 --out "$W/demos-search" --size 64 \
  --epsilon 0.03 --burst 4 --search --seed 7 --report "$W/expert-search.json" --quiet
# 3. Imitation pre-training of rocket2-tiny (checkpoints every 250 steps; --resume continues).
$RT il --data "$W/demos-search" --config rocket2-tiny --out "$W/run-il3" --steps 4000 \
  --batch 16 --seq-len 32 --lr 3e-4 --warmup 200 --val-every 250 --checkpoint-every 250 \
  --val-windows 128 --seed 1 --quiet
# 4. Export the checkpoint as the deployed artefact.
target/release/export --config rocket2-tiny --weights "$W/run-il3/checkpoint.safetensors" --out "$W/run-il3/onnx"
mkdir -p "$W/eval2"
# 5. Evaluate on held-out tasks: the expert on 200 tasks a cell; random and the IL policy
#    (through the exported graphs, greedy and sampled) on 40 a cell.
$RT eval --policy expert --tasks "$W/tasks-heldout" --per-cell 200 --report "$W/eval2/expert.json" --quiet
$RT eval --policy random --tasks "$W/tasks-heldout" --per-cell 40 --report "$W/eval2/random.json" --quiet
$RT eval --policy "$W/run-il3/onnx" --tasks "$W/tasks-heldout" --per-cell 40 --report "$W/eval2/il3.json" --quiet
$RT eval --policy "$W/run-il3/onnx" --tasks "$W/tasks-heldout" --per-cell 40 --sample 1 \
  --report "$W/eval2/il3-sampled.json" --quiet
# 6. The same artefact in edge-run (mock camera, mock car).
target/release/edge-run --camera mock --goal configs/demo/goal.png --goal-mask configs/demo/goal_mask.png \
  --model "$W/run-il3/onnx" --max-steps 20 --no-deadline
