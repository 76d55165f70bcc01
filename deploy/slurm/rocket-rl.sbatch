#!/usr/bin/env bash
# The paper's layout on Slurm: 1 trainer node (GPU) + 3 rollout nodes, 72 envs in all.
# NATS runs on the first node next to the trainer; fragments and weights go to a shared
# filesystem (the NAS) at $STORE. Submit from the repository root:
#
#   sbatch deploy/slurm/rocket-rl.sbatch
#
# Override with the environment: RUN, STORE, CONFIG, INIT, TASKS, WORKERS_PER_NODE,
# ENVS_PER_WORKER, ROCKET_TRAIN (the rocket-train binary), NATS_SERVER.
#SBATCH --job-name=rocket-rl
#SBATCH --nodes=4
#SBATCH --ntasks-per-node=1
#SBATCH --cpus-per-task=24
#SBATCH --time=24:00:00
#SBATCH --output=rocket-rl-%j.log
set -euo pipefail

RUN=${RUN:-exp1}
STORE=${STORE:-$PWD/store}                 # on the shared filesystem
CONFIG=${CONFIG:-configs/train/rl.toml}
INIT=${INIT:-runs/il/checkpoint.safetensors}
TASKS=${TASKS:-data/tasks}
OUT=${OUT:-runs/$RUN}
WORKERS_PER_NODE=${WORKERS_PER_NODE:-8}
ENVS_PER_WORKER=${ENVS_PER_WORKER:-3}      # 3 nodes x 8 workers x 3 envs = 72 envs
ROCKET_TRAIN=${ROCKET_TRAIN:-target/release/rocket-train}
NATS_SERVER=${NATS_SERVER:-nats-server}

mapfile -t NODES < <(scontrol show hostnames "$SLURM_JOB_NODELIST")
HEAD=${NODES[0]}
NATS_URL="nats://$HEAD:4222"
mkdir -p "$STORE" "$OUT"

# 1. NATS with JetStream on the head node (file storage in the job's scratch space).
srun --nodes=1 --ntasks=1 --nodelist="$HEAD" --cpus-per-task=2 \
  "$NATS_SERVER" -js -sd "${TMPDIR:-/tmp}/rocket-nats-$SLURM_JOB_ID" -p 4222 &
NATS_PID=$!
for _ in $(seq 100); do
  (exec 3<>"/dev/tcp/$HEAD/4222") 2>/dev/null && break
  sleep 0.2
done

# 2. The trainer on the head node's GPU (--resume: a requeued job continues the run).
srun --nodes=1 --ntasks=1 --nodelist="$HEAD" --gres=gpu:1 \
  "$ROCKET_TRAIN" trainer --nats "$NATS_URL" --store "$STORE" --run "$RUN" \
    --config "$CONFIG" --init "$INIT" --tasks "$TASKS" --out "$OUT" --resume \
    --device cuda --quiet &
TRAINER_PID=$!

# 3. Workers on the other nodes; they exit by themselves when the trainer ends the run.
for node in "${NODES[@]:1}"; do
  for i in $(seq "$WORKERS_PER_NODE"); do
    srun --nodes=1 --ntasks=1 --nodelist="$node" --cpus-per-task=3 --overlap \
      "$ROCKET_TRAIN" worker --nats "$NATS_URL" --store "$STORE" --run "$RUN" \
        --envs "$ENVS_PER_WORKER" --threads 1 --seed "$i" &
  done
done

wait "$TRAINER_PID"
status=$?
sleep 10     # let the workers see the stop flag and leave
kill "$NATS_PID" 2>/dev/null || true
wait || true
exit "$status"
