# TLS material and the bearer token for the learner's gRPC port, mounted at
# /etc/dehp/tls. The learner and the actors read `token` (--token_file); the
# certificates are used once TLS is switched on (see learner.yaml). An empty
# token makes the learner refuse to start ("token file ... is empty"), so a
# deployment cannot run unauthenticated by accident. Replace the
# placeholders with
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
