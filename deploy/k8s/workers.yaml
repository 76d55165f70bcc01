# Rollout workers: CPU only, any number; scale with `kubectl scale deploy/rocket-workers
# --replicas N` while the run goes on (a worker joins and leaves at any time). Size the
# replicas from docs/DISTRIBUTED.md (measured env steps/s per worker and per trainer GPU).
apiVersion: apps/v1
kind: Deployment
metadata:
  name: rocket-workers
  labels: {app: rocket-workers}
spec:
  replicas: 24
  selector:
    matchLabels: {app: rocket-workers}
  template:
    metadata:
      labels: {app: rocket-workers}
    spec:
      containers:
        - name: worker
          image: rocket-train:latest
          command: ["rocket-train"]
          args:
            - worker
            - --nats
            - nats://nats:4222
            - --store
            - /store
            - --run
            - exp1
            - --envs
            - "3"
            - --threads
            - "1"
          resources:
            requests: {cpu: "3", memory: 6Gi}
            limits: {memory: 8Gi}
          volumeMounts:
            - {name: store, mountPath: /store}
      volumes:
        - name: store
          persistentVolumeClaim: {claimName: rocket-store}
