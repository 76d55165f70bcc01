# The fragment and weights store: a ReadWriteMany volume (NFS, CephFS, a NAS) mounted at
# /store by the trainer and every worker, passed as `--store /store`. For S3 instead, build
# rocket-train with `--features train/s3`, pass `--store s3://BUCKET/PREFIX`, and give the
# pods AWS_ACCESS_KEY_ID / AWS_SECRET_ACCESS_KEY / AWS_REGION (e.g. from a Secret); drop this
# claim and the `store` volumes then.
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: rocket-store
spec:
  accessModes: [ReadWriteMany]
  resources:
    requests: {storage: 200Gi}
