#!/usr/bin/env bash
# The near-task IL → RL experiment of docs/TRAINING.md §6 (run s5): a short imitation run on
# near toy approach tasks, then PPO on near tasks with a 20-step limit (the expert needs ~14),
# each policy evaluated sampled and greedy on 128 held-out tasks before and after. About 15
# minutes alone on 2 cores. Scratch goes to $WORK. Usage: scripts/rl_toy_near.sh [WORK]
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
W=${1:-/work/scratch/toy-near}
RT=target/release/rocket-train
mkdir -p "$W/eval"
cargo build --release --locked -p train --bin rocket-train -p export --bin export
$RT synth --toy --count 64 --seed 1 --time-limit 60 --out "$W/near"
$RT synth --toy --count 64 --seed 1 --time-limit 20 --out "$W/near20"
$RT synth --toy --count 128 --seed 9 --time-limit 20 --out "$W/near20-held"
$RT expert --tasks "$W/near" --episodes 128 --out "$W/demos" --size 64 --epsilon 0.03 --search --seed 3 --quiet
$RT il --data "$W/demos" --config rocket2-tiny --out "$W/il" --steps 100 --batch 8 --seq-len 32 \
  --lr 3e-4 --warmup 50 --val-every 100 --checkpoint-every 100 --val-windows 8 --seed 1 --quiet
$RT rl --config configs/train/rl-toy-near.toml --init "$W/il/checkpoint.safetensors" \
  --tasks "$W/near20" --out "$W/rl"
for run in il rl; do
  target/release/export --config rocket2-tiny --weights "$W/$run/checkpoint.safetensors" --out "$W/$run/onnx"
  $RT eval --policy "$W/$run/onnx" --tasks "$W/near20-held" --sample 1 --report "$W/eval/$run-sampled.json" --quiet
  $RT eval --policy "$W/$run/onnx" --tasks "$W/near20-held" --report "$W/eval/$run-greedy.json" --quiet
done
$RT eval --policy expert --tasks "$W/near20-held" --report "$W/eval/expert.json" --quiet
$RT eval --policy random --tasks "$W/near20-held" --report "$W/eval/random.json" --quiet
for r in "$W"/eval/*.json; do
  python3 -c 'import json,sys; o=json.load(open(sys.argv[1]))["overall"]; print("%s: %.3f of %d" % (sys.argv[1], o["success"], o["episodes"]))' "$r"
done
