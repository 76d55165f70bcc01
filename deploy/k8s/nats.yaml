# NATS with JetStream (file storage on a persistent volume) for the run's indices, weights
# versions and worker leases. One replica is enough for one training run; for a clustered
# NATS use the official Helm chart instead (docs/DISTRIBUTED.md).
apiVersion: v1
kind: Service
metadata:
  name: nats
  labels: {app: nats}
spec:
  selector: {app: nats}
  ports:
    - {name: client, port: 4222, targetPort: 4222}
    - {name: monitor, port: 8222, targetPort: 8222}
---
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: nats
  labels: {app: nats}
spec:
  serviceName: nats
  replicas: 1
  selector:
    matchLabels: {app: nats}
  template:
    metadata:
      labels: {app: nats}
    spec:
      containers:
        - name: nats
          # Pinned; any nats-server >= 2.9 with JetStream works (CI tests against 2.9.10).
          image: nats:2.10.24-alpine
          args: ["-js", "-sd", "/data/jetstream", "-m", "8222"]
          ports:
            - {name: client, containerPort: 4222}
            - {name: monitor, containerPort: 8222}
          readinessProbe:
            httpGet: {path: /healthz, port: 8222}
          resources:
            requests: {cpu: "1", memory: 1Gi}
            limits: {memory: 2Gi}
          volumeMounts:
            - {name: jetstream, mountPath: /data}
  volumeClaimTemplates:
    - metadata:
        name: jetstream
      spec:
        accessModes: [ReadWriteOnce]
        resources:
          requests: {storage: 10Gi}
