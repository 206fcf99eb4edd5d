# What `kubectl apply -k deploy/kubernetes/` applies: the namespace, the coordinator, the
# workers and the NetworkPolicies (the ScaledObject in autoscaling/ is applied apart: it needs
# KEDA). The image is named here, once, for every container (the manifests' `image:
# trot:latest` is what this entry rewrites): for an image pushed to your registry, set
#   newName: registry.example.com/trot
#   newTag: "0.1.0"
# The image runs only on the CPU architecture of the machine that built it.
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
