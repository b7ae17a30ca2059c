# The learner: exactly one replica (it holds the training state). A
# StatefulSet gives it a stable identity and its own PVC; a restarted pod
# resumes from the newest valid checkpoint on that PVC. On SIGTERM (pod
# deletion, node drain) it stops ingesting, finishes the iteration it is
# learning and checkpoints, within terminationGracePeriodSeconds.
apiVersion: v1
kind: Service
metadata:
  name: dehp-learner
  labels:
    app.kubernetes.io/name: dehp
    app.kubernetes.io/component: learner
spec:
  # Actors reach the learner here: dehp-learner.<namespace>.svc:50051. A
  # ClusterIP keeps the address stable across learner restarts.
  type: ClusterIP
  selector:
    app.kubernetes.io/name: dehp
    app.kubernetes.io/component: learner
  ports:
    - name: grpc
      port: 50051
      targetPort: grpc
      protocol: TCP
      appProtocol: grpc
---
# Governs the StatefulSet's pod identity (dehp-learner-0.dehp-learner-pods).
apiVersion: v1
kind: Service
metadata:
  name: dehp-learner-pods
  labels:
    app.kubernetes.io/name: dehp
    app.kubernetes.io/component: learner
spec:
  clusterIP: None
  selector:
    app.kubernetes.io/name: dehp
    app.kubernetes.io/component: learner
  ports:
    - name: grpc
      port: 50051
      targetPort: grpc
---
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: dehp-learner
  labels:
    app.kubernetes.io/name: dehp
    app.kubernetes.io/component: learner
spec:
  serviceName: dehp-learner-pods
  replicas: 1
  selector:
    matchLabels:
      app.kubernetes.io/name: dehp
      app.kubernetes.io/component: learner
  template:
    metadata:
      labels:
        app.kubernetes.io/name: dehp
        app.kubernetes.io/component: learner
    spec:
      # drain: finish one iteration's PPO epochs and write a checkpoint
      terminationGracePeriodSeconds: 120
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
      containers:
        - name: learner
          image: dehp
          args:
            - dehp-learner
            - --host=0.0.0.0
            - --port=50051
            - --policy=/var/lib/dehp/policy/policy.ckpt
            - --task=/etc/dehp/config/task.textproto
            - --config=/etc/dehp/config/train.textproto
            - --out=/var/lib/dehp/run
            # every registered actor completes each iteration; scale actors freely
            - --actors=0
            # every call but the gRPC health probes must carry the Secret's token
            # (TLS: add --tls_cert=/etc/dehp/tls/tls.crt --tls_key=/etc/dehp/tls/tls.key
            # here and --tls_ca=/etc/dehp/tls/ca.crt to the actors; kubelet's grpc
            # probes speak plaintext, so switch them to an exec probe running
            # `dehp status --tls_ca=... --token_file=...` when you do)
            - --token_file=/etc/dehp/tls/token
          ports:
            - name: grpc
              containerPort: 50051
              protocol: TCP
          # grpc.health.v1 on the served port: SERVING once listening,
          # NOT_SERVING from the moment it drains.
          startupProbe:
            grpc:
              port: 50051
            periodSeconds: 2
            failureThreshold: 60
          readinessProbe:
            grpc:
              port: 50051
            periodSeconds: 5
            failureThreshold: 2
          livenessProbe:
            grpc:
              port: 50051
            periodSeconds: 10
            timeoutSeconds: 5
            failureThreshold: 6
          resources:
            requests:
              cpu: "2"
              memory: 4Gi
            limits:
              memory: 8Gi
          volumeMounts:
            - name: run
              mountPath: /var/lib/dehp/run
            - name: policy
              mountPath: /var/lib/dehp/policy
              readOnly: true
            - name: config
              mountPath: /etc/dehp/config
              readOnly: true
            - name: tls
              mountPath: /etc/dehp/tls
              readOnly: true
      volumes:
        - name: policy
          persistentVolumeClaim:
            claimName: dehp-policy
            readOnly: true
        - name: config
          configMap:
            name: dehp-run-config
        - name: tls
          secret:
            secretName: dehp-tls
            defaultMode: 0440
  # checkpoints, metrics.jsonl, head.ckpt: survive pod restarts and rescheduling
  volumeClaimTemplates:
    - metadata:
        name: run
      spec:
        accessModes: [ReadWriteOnce]
        resources:
          requests:
            storage: 10Gi
