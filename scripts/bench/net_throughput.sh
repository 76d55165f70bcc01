#!/bin/bash
# Networked RL throughput (docs/BENCHMARKS.md, docs/DISTRIBUTED.md): a local nats-server with
# JetStream, `rocket-train trainer` and W = 1, 2, 4 `rocket-train worker` processes of 4 envs
# each, a directory object store; 16 iterations of 8 fragments × 32 steps each. Prints one
# line per W: `net_throughput workers=W env_steps_per_s=… index_bytes_per_fragment=…
# store_bytes_per_fragment=…`.
# Usage: net_throughput.sh IL_CHECKPOINT TASK_STORE [W...]
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/../.."
O=${OUT:-/tmp/net-bench}
RT=target/release/rocket-train
INIT=${1:?usage: net_throughput.sh IL_CHECKPOINT TASK_STORE [W...]}
TASKS=${2:?usage: net_throughput.sh IL_CHECKPOINT TASK_STORE [W...]}
shift 2
WS=("$@"); [[ ${#WS[@]} -gt 0 ]] || WS=(1 2 4)
rm -rf "$O"; mkdir -p "$O"
PORT=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])')
NATS_SERVER=${NATS_SERVER:-$(command -v nats-server || echo /usr/sbin/nats-server)}
"$NATS_SERVER" -a 127.0.0.1 -p "$PORT" -js -sd "$O/js" 2>"$O/nats.log" &
NATS=$!
trap 'kill $NATS 2>/dev/null; kill $(jobs -p) 2>/dev/null || true' EXIT
sleep 1
cat > "$O/rl.toml" <<EOT
model = "rocket2-tiny"
iterations = 16
envs = 4
fragment_len = 32
fragments_per_update = 8
checkpoint_every = 100
batch_deadline_ms = 20
seed = 1
[ppo]
lr = 1e-4
minibatch = 8
[replay]
capacity = 64
max_staleness = 2
max_reuse = 2
EOT
for W in "${WS[@]}"; do
  run=b$W
  s=$(date +%s.%N)
  $RT trainer --nats "nats://127.0.0.1:$PORT" --store "$O/store" --run "$run" --config "$O/rl.toml" \
    --init "$INIT" --tasks "$TASKS" --out "$O/run-$run" --threads 1 --quiet 2>"$O/trainer-$run.log" &
  T=$!
  for i in $(seq "$W"); do
    $RT worker --nats "nats://127.0.0.1:$PORT" --store "$O/store" --run "$run" --threads 1 --seed "$i" \
      2>"$O/worker-$run-$i.log" &
  done
  wait "$T"
  e=$(date +%s.%N)
  wait $(jobs -p | grep -v "^$NATS$") 2>/dev/null || true
  python3 - "$W" "$s" "$e" "$O/run-$run" <<'PY'
import json, statistics, sys
w, s, e, run = int(sys.argv[1]), float(sys.argv[2]), float(sys.argv[3]), sys.argv[4]
L = [json.loads(l) for l in open(f"{run}/metrics.jsonl")]
c = json.load(open(f"{run}/net_state.json"))["counts"]
med = statistics.median(m["env_steps_per_s"] for m in L[3:])
learn = statistics.median(m["update"]["steps"] / m["update_s"] for m in L[3:] if m.get("update_s"))
n = max(c["received"], 1)
print(f"net_throughput workers={w} env_steps_per_s={med:.0f} learner_steps_per_s={learn:.0f} wall_env_steps_per_s={L[-1]['env_steps']/(e-s):.0f} "
      f"index_bytes_per_fragment={c['index_bytes']/n:.0f} store_bytes_per_fragment={c['store_bytes']/n:.0f} "
      f"fragments={c['received']} corrupt={c['corrupt']} live_workers_last={L[-1]['live_workers']}")
PY
done
