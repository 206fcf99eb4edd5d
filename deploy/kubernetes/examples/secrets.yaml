# What the two Secrets hold, for reference: make them from the files `trot certs` writes, as
# deploy/kubernetes/README.md shows (`kubectl create secret generic ... --from-file`), rather
# than from this file, whose values are placeholders and would not start a cluster.
#
# trot-coordinator: its certificate and key, and both tokens (it checks them).
# trot-worker: the CA that signed the coordinator's certificate, and the worker token.
# trot-client: for a client inside the cluster, the CA and the client token.
apiVersion: v1
kind: Secret
metadata:
  name: trot-coordinator
  namespace: trot
type: Opaque
stringData:
  server.pem: "-----BEGIN CERTIFICATE----- (server.pem from trot certs) -----END CERTIFICATE-----"
  server-key.pem: "-----BEGIN PRIVATE KEY----- (server-key.pem from trot certs) -----END PRIVATE KEY-----"
  worker-token: "(worker-token from trot certs)"
  client-token: "(client-token from trot certs)"
---
apiVersion: v1
kind: Secret
metadata:
  name: trot-worker
  namespace: trot
type: Opaque
stringData:
  ca.pem: "-----BEGIN CERTIFICATE----- (ca.pem from trot certs) -----END CERTIFICATE-----"
  worker-token: "(worker-token from trot certs)"
---
apiVersion: v1
kind: Secret
metadata:
  name: trot-client
  namespace: trot
type: Opaque
stringData:
  ca.pem: "-----BEGIN CERTIFICATE----- (ca.pem from trot certs) -----END CERTIFICATE-----"
  client-token: "(client-token from trot certs)"
