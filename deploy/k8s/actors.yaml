# Actors: stateless, so a Deployment; `replicas` is the scaling knob
# (kubectl scale deployment/dehp-actor --replicas=N). Each one registers with
# the learner under its pod name and reconnects with backoff when the learner
# restarts.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: dehp-actor
  labels:
    app.kubernetes.io/name: dehp
    app.kubernetes.io/component: actor
spec:
  replicas: 4
  selector:
    matchLabels:
      app.kubernetes.io/name: dehp
      app.kubernetes.io/component: actor
  template:
    metadata:
      labels:
        app.kubernetes.io/name: dehp
        app.kubernetes.io/component: actor
    spec:
      terminationGracePeriodSeconds: 10
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
      containers:
        - name: actor
          image: dehp
          args:
            - dehp-actor
            - --learner=dehp-learner:50051
            - --policy=/var/lib/dehp/policy/policy.ckpt
            - --task=/etc/dehp/config/task.textproto
            - --config=/etc/dehp/config/train.textproto
            # matches requests.cpu: one env/sampler thread per core
            - --threads=2
            # ride out a learner restart (reschedule + checkpoint restore)
            - --give_up_seconds=600
            - --token_file=/etc/dehp/tls/token
          resources:
            requests:
              cpu: "2"
              memory: 1Gi
            limits:
              memory: 2Gi
          volumeMounts:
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
