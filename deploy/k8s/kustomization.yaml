# DEHP on Kubernetes: one learner (StatefulSet, checkpoints on a PVC) and a
# Deployment of actors. `kubectl apply -k deploy/k8s` (set the namespace and
# image below or in an overlay).
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
labels:
  - pairs:
      app.kubernetes.io/part-of: dehp
resources:
  - config.yaml
  - secret.yaml
  - policy-pvc.yaml
  - learner.yaml
  - actors.yaml
images:
  - name: dehp
    newName: registry.example.org/dehp
    newTag: latest
