# The frozen base policy (dehp pretrain output), shared read-only by the
# learner and all actors. A policy checkpoint is too large for a ConfigMap
# (1 MiB); copy it in once (see deploy/README.md). Needs a storage class
# offering ReadOnlyMany (NFS, CephFS, most cloud file stores).
apiVersion: v1
kind: PersistentVolumeClaim
metadata:
  name: dehp-policy
  labels:
    app.kubernetes.io/name: dehp
spec:
  accessModes: [ReadOnlyMany]
  resources:
    requests:
      storage: 1Gi
