# The trainer: one GPU, PPO updates, the replay; it puts the run's inputs (config, reference
# checkpoint, tasks) in the store for the workers. The run directory (checkpoints, metrics,
# the consumption ledger) lives on the store volume so a restarted pod resumes (--resume).
apiVersion: apps/v1
kind: Deployment
metadata:
  name: rocket-trainer
  labels: {app: rocket-trainer}
spec:
  replicas: 1
  strategy: {type: Recreate}
  selector:
    matchLabels: {app: rocket-trainer}
  template:
    metadata:
      labels: {app: rocket-trainer}
    spec:
      containers:
        - name: trainer
          # Build from this repository (README "Training") and push to your registry.
          image: rocket-train:latest
          command: ["rocket-train"]
          args:
            - trainer
            - --nats
            - nats://nats:4222
            - --store
            - /store
            - --run
            - exp1
            - --config
            - /store/inputs/rl.toml
            - --init
            - /store/inputs/il.safetensors
            - --tasks
            - /store/inputs/tasks
            - --out
            - /store/runs/exp1
            - --resume
            - --device
            - cuda
            - --quiet
          resources:
            requests: {cpu: "8", memory: 32Gi, nvidia.com/gpu: 1}
            limits: {memory: 64Gi, nvidia.com/gpu: 1}
          volumeMounts:
            - {name: store, mountPath: /store}
      volumes:
        - name: store
          persistentVolumeClaim: {claimName: rocket-store}
