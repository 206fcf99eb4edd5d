# Who may talk to whom. Once a pod is selected by a policy, only what a policy admits reaches
# it (or leaves it):
# - the coordinator's port 50051 admits workers and clients (pods of this namespace labelled
#   app.kubernetes.io/component=client), its probe port 50052 KEDA's operator, and its HTTP
#   port 9090 Prometheus; it dials nobody, so it may send nothing;
# - workers admit nothing (they serve no port) and may reach only the coordinator's port 50051
#   and the cluster's DNS.
# The kubelet's probes and `kubectl port-forward` come from the node, which most network
# plugins let through whatever the policy (check yours).
#
# Three selectors below name pods of other projects, as their usual installs label them; if
# yours differ, change them here (each is marked ASSUMED):
# - KEDA's operator: namespace `keda`, label app.kubernetes.io/name=keda-operator (KEDA's
#   Helm chart and release manifests);
# - Prometheus: namespace `monitoring`, label app.kubernetes.io/name=prometheus (the
#   Prometheus Operator's and kube-prometheus-stack's pods);
# - the cluster DNS: namespace `kube-system`, label k8s-app=kube-dns (the label kubeadm's
#   CoreDNS keeps from kube-dns, as most distributions do; check `kubectl -n kube-system get
#   pods --show-labels`).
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
        # ASSUMED: KEDA's namespace and its operator's label.
        - namespaceSelector:
            matchLabels:
              kubernetes.io/metadata.name: keda
          podSelector:
            matchLabels:
              app.kubernetes.io/name: keda-operator
      ports:
        - port: 50052
          protocol: TCP
    - from:
        # ASSUMED: Prometheus's namespace and its pods' label.
        - namespaceSelector:
            matchLabels:
              kubernetes.io/metadata.name: monitoring
          podSelector:
            matchLabels:
              app.kubernetes.io/name: prometheus
      ports:
        - port: 9090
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
        # ASSUMED: the cluster DNS's namespace and label.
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
