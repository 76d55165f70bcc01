#!/bin/bash
# RL end-to-end throughput (docs/BENCHMARKS.md): in-process lockstep, in-process async
# resets, 2 worker processes; 16 iterations each. Usage: rl_throughput.sh IL_CHECKPOINT TASK_STORE
set -e
cd "$(dirname "${BASH_SOURCE[0]}")/../.."
O=${OUT:-/tmp/rl-bench}
RT=target/release/rocket-train
mkdir -p "$O"
INIT=${1:?usage: rl_throughput.sh IL_CHECKPOINT TASK_STORE}
TASKS=${2:?usage: rl_throughput.sh IL_CHECKPOINT TASK_STORE}
for v in lockstep async workers2; do
  case $v in
    lockstep) extra="envs = 8"; ;;
    async) extra=$'envs = 8\nbatch_deadline_ms = 20'; ;;
    workers2) extra=$'envs = 4\nworkers = 2\nbatch_deadline_ms = 20'; ;;
  esac
  cat > $O/$v.toml <<EOT
model = "rocket2-tiny"
iterations = 16
$extra
fragment_len = 32
fragments_per_update = 8
checkpoint_every = 100
seed = 1
[ppo]
lr = 1e-4
minibatch = 8
[replay]
capacity = 64
max_staleness = 2
max_reuse = 2
EOT
  rm -rf $O/run-$v
  s=$(date +%s.%N)
  $RT rl --config $O/$v.toml --init $INIT --tasks $TASKS --out $O/run-$v --threads 2 --quiet
  e=$(date +%s.%N)
  python3 - "$v" "$s" "$e" "$O" <<'PY'
import json,sys,statistics
v,s,e,o=sys.argv[1],float(sys.argv[2]),float(sys.argv[3]),sys.argv[4]
L=[json.loads(l) for l in open(f'{o}/run-{v}/metrics.jsonl')]
tail=L[3:]
print(v, 'median env-steps/s (its 4-16):', round(statistics.median(m['env_steps_per_s'] for m in tail)), 'total', L[-1]['env_steps'], 'steps in', round(e-s,1), 's wall =', round(L[-1]['env_steps']/(e-s)), '/s incl. start-up; stale dropped', L[-1]['dropped_stale'])
PY
done
