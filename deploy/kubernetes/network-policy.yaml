# Who may talk to whom. Once a pod is selected by a policy, only what a policy admits reaches
# it (or leaves it):
# - the coordinator's port 50051 admits workers and clients (pods of this namespace labelled
#   app.kubernetes.io/component=client), and its probe port 50052 KEDA's operator (namespace
#   keda); it dials nobody, so it may send nothing;
# - workers admit nothing (they serve no port) and may reach only the coordinator's port 50051
#   and the cluster's DNS.
# The kubelet's probes and `kubectl port-forward` come from the node, which most network
# plugins let through whatever the policy (check yours).
apiVersion: networking.k8s.io/v1
kind: NetworkPolicy
metadata:
  name: trot-coordinator
  namespace: trot
spec:
  podSelector:
    matchLabels:
      app.kubernetes.io/name: trot
      app.kubernetes.io/component: coordinator
  policyTypes: ["Ingress", "Egress"]
  ingress:
    - from:
        - podSelector:
            matchLabels:
              app.kubernetes.io/name: trot
              app.kubernetes.io/component: worker
        - podSelector:
            matchLabels:
              app.kubernetes.io/name: trot
              app.kubernetes.io/component: client
      ports:
        - port: 50051
          protocol: TCP
    - from:
        - namespaceSelector:
            matchLabels:
              kubernetes.io/metadata.name: keda
          podSelector:
            matchLabels:
              app.kubernetes.io/name: keda-operator
      ports:
        - port: 50052
          protocol: TCP
  egress: []
---
apiVersion: networking.k8s.io/v1
kind: NetworkPolicy
metadata:
  name: trot-worker
  namespace: trot
spec:
  podSelector:
    matchLabels:
      app.kubernetes.io/name: trot
      app.kubernetes.io/component: worker
  policyTypes: ["Ingress", "Egress"]
  ingress: []
  egress:
    - to:
        - podSelector:
            matchLabels:
              app.kubernetes.io/name: trot
              app.kubernetes.io/component: coordinator
      ports:
        - port: 50051
          protocol: TCP
    - to:
        - namespaceSelector:
            matchLabels:
              kubernetes.io/metadata.name: kube-system
          podSelector:
            matchLabels:
              k8s-app: kube-dns
      ports:
        - port: 53
          protocol: UDP
        - port: 53
          protocol: TCP
