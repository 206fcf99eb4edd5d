# The namespace trot runs in. Every manifest here names it, and the ScaledObject dials the
# coordinator by its name in it (trot-coordinator.trot.svc.cluster.local). Its pods meet the
# "restricted" Pod Security Standard, so the namespace enforces it.
apiVersion: v1
kind: Namespace
metadata:
  name: trot
  labels:
    pod-security.kubernetes.io/enforce: restricted
    pod-security.kubernetes.io/enforce-version: latest
