# TLS material and a bearer token for the learner's gRPC port. The service
# does NOT use them yet (dehp-learner listens with insecure credentials and
# checks no token): they are mounted at /etc/dehp/tls as the intended
# interface. Replace the placeholders with
#   kubectl create secret generic dehp-tls --from-file=ca.crt --from-file=tls.crt \
#       --from-file=tls.key --from-literal=token=$(openssl rand -hex 32) \
#       --dry-run=client -o yaml
apiVersion: v1
kind: Secret
metadata:
  name: dehp-tls
  labels:
    app.kubernetes.io/name: dehp
type: Opaque
stringData:
  ca.crt: ""
  tls.crt: ""
  tls.key: ""
  token: ""
