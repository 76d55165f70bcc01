#!/usr/bin/env bash
# The toy IL → RL experiment of docs/TRAINING.md §6: imitation on near toy approach tasks,
# then PPO on far ones, each policy evaluated (sampled) on held-out toy tasks before and
# after. About 25 minutes on 2 cores. Scratch goes to $WORK. Usage: scripts/rl_toy.sh [WORK]
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
W=${1:-/work/scratch/toy}
RT=target/release/rocket-train
mkdir -p "$W"
cargo build --release --locked -p train --bin rocket-train -p export --bin export
$RT synth --toy --count 64 --seed 1 --time-limit 60 --out "$W/near"
$RT synth --toy --count 128 --seed 9 --time-limit 60 --out "$W/near-held"
$RT synth --toy --count 64 --seed 11 --time-limit 60 --toy-distance 6,12 --toy-angle 60 --out "$W/far"
$RT synth --toy --count 128 --seed 12 --time-limit 60 --toy-distance 6,12 --toy-angle 60 --out "$W/far-held"
$RT expert --tasks "$W/near" --episodes 128 --out "$W/demos" --size 64 --epsilon 0.03 --search --seed 3 --quiet
$RT il --data "$W/demos" --config rocket2-tiny --out "$W/il" --steps 300 --batch 8 --seq-len 32 \
  --lr 3e-4 --warmup 50 --val-every 300 --checkpoint-every 300 --val-windows 8 --seed 1 --quiet
target/release/export --config rocket2-tiny --weights "$W/il/checkpoint.safetensors" --out "$W/il/onnx"
for held in near-held far-held; do
  $RT eval --policy "$W/il/onnx" --tasks "$W/$held" --sample 1 --report "$W/eval/il-$held.json" --quiet
done
$RT rl --config configs/train/rl-toy.toml --init "$W/il/checkpoint.safetensors" --tasks "$W/far" --out "$W/rl"
target/release/export --config rocket2-tiny --weights "$W/rl/checkpoint.safetensors" --out "$W/rl/onnx"
$RT eval --policy "$W/rl/onnx" --tasks "$W/far-held" --sample 1 --report "$W/eval/rl-far-held.json" --quiet
