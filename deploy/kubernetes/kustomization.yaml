# What `kubectl apply -k deploy/kubernetes/` applies: the namespace, the coordinator, the
# workers and the NetworkPolicies (the ScaledObject in autoscaling/ is applied apart: it needs
# KEDA). The image is named here once, for every container: set newName (and newTag) to where
# your cluster pulls it from, e.g. `kubectl kustomize edit`-free:
#   newName: registry.example.com/trot
#   newTag: "0.1.0"
# The manifests say image: trot:latest, which this entry rewrites.
apiVersion: kustomize.config.k8s.io/v1beta1
kind: Kustomization
resources:
  - namespace.yaml
  - coordinator.yaml
  - workers.yaml
  - network-policy.yaml
images:
  - name: trot
    newName: trot
    newTag: latest
