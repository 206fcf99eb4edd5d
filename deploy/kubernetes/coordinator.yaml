# The coordinator: a StatefulSet of exactly one pod (one coordinator per data folder: it locks
# the folder), its SQLite store on a ReadWriteOnce volume of block storage, and a headless
# Service that gives the pod a stable name for workers, clients and KEDA.
#
# Port 50051: workers and clients, TLS and tokens (from the Secret trot-coordinator).
# Port 50052 (--probe-listen): plain text, no token, for what can do neither: the kubelet's
# gRPC probes and KEDA. It serves grpc.health.v1 and KEDA's external scaler only, never runs
# or workers (docs/cluster.md, "Probes and autoscaling").
# Port 9090 (--http-listen): Prometheus metrics (/metrics) and the dashboard, TLS with the
# same certificate, the client token on everything but the dashboard's page
# (docs/operations.md); the pod's prometheus.io annotations say where to scrape.
apiVersion: v1
kind: Service
metadata:
  name: trot-coordinator
  namespace: trot
  labels:
    app.kubernetes.io/name: trot
    app.kubernetes.io/component: coordinator
spec:
  # Headless: the name resolves to the pod itself, trot-coordinator-0.
  clusterIP: None
  selector:
    app.kubernetes.io/name: trot
    app.kubernetes.io/component: coordinator
  ports:
    - name: grpc
      port: 50051
      targetPort: grpc
      appProtocol: grpc
    - name: probe
      port: 50052
      targetPort: probe
      appProtocol: grpc
    - name: http
      port: 9090
      targetPort: http
      appProtocol: https
---
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: trot-coordinator
  namespace: trot
  labels:
    app.kubernetes.io/name: trot
    app.kubernetes.io/component: coordinator
spec:
  # One, never more: a second coordinator cannot open the same store.
  replicas: 1
  serviceName: trot-coordinator
  selector:
    matchLabels:
      app.kubernetes.io/name: trot
      app.kubernetes.io/component: coordinator
  template:
    metadata:
      labels:
        app.kubernetes.io/name: trot
        app.kubernetes.io/component: coordinator
      # For a Prometheus that discovers pods by these annotations (its scrape job supplies
      # the CA and the client token: deploy/kubernetes/README.md, "Metrics").
      annotations:
        prometheus.io/scrape: "true"
        prometheus.io/scheme: https
        prometheus.io/port: "9090"
        prometheus.io/path: /metrics
    spec:
      # It calls no Kubernetes API.
      automountServiceAccountToken: false
      enableServiceLinks: false
      # Past the coordinator's --grace (10 s): it stops issuing tasks, tells workers Goodbye,
      # folds its store's log into the file and exits 0 well before the kubelet kills it.
      terminationGracePeriodSeconds: 30
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        # The volume and the Secret's files belong to the image's group.
        fsGroup: 10001
        fsGroupChangePolicy: OnRootMismatch
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: coordinator
          # Built by deploy/container/build.sh and loaded into the cluster's nodes (or pushed
          # to your registry: name it once, in kustomization.yaml's images). IfNotPresent,
          # since `latest` would otherwise always be pulled.
          image: trot:latest
          imagePullPolicy: IfNotPresent
          args:
            - coordinator
            - --listen=0.0.0.0:50051
            - --probe-listen=0.0.0.0:50052
            - --http-listen=0.0.0.0:9090
            - --data=/data
            - --tls-cert=/etc/trot/server.pem
            - --tls-key=/etc/trot/server-key.pem
            - --worker-token-file=/etc/trot/worker-token
            - --client-token-file=/etc/trot/client-token
            - --grace=10
          ports:
            - name: grpc
              containerPort: 50051
            - name: probe
              containerPort: 50052
            - name: http
              containerPort: 9090
          # Kubernetes' own gRPC probes (grpc.health.v1, plain text) on the probe port. Until
          # the store is open and the runs resumed nothing answers; the startup probe allows
          # two minutes for that before liveness counts.
          startupProbe:
            grpc:
              port: 50052
            periodSeconds: 2
            failureThreshold: 60
          livenessProbe:
            grpc:
              port: 50052
            periodSeconds: 10
            timeoutSeconds: 5
            failureThreshold: 3
          readinessProbe:
            grpc:
              port: 50052
              service: trot.v1.TrotService
            periodSeconds: 5
            timeoutSeconds: 2
          resources:
            requests:
              cpu: 500m
              memory: 256Mi
            limits:
              memory: 1Gi
          securityContext:
            runAsNonRoot: true
            runAsUser: 10001
            runAsGroup: 10001
            readOnlyRootFilesystem: true
            allowPrivilegeEscalation: false
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: data
              mountPath: /data
            - name: secrets
              mountPath: /etc/trot
              readOnly: true
            # SQLite's temporary files (large sorts), off the read-only root.
            - name: tmp
              mountPath: /tmp
      volumes:
        - name: secrets
          secret:
            secretName: trot-coordinator
            defaultMode: 0440
        - name: tmp
          emptyDir:
            sizeLimit: 256Mi
  # The store: one SQLite file and its write-ahead log, on a disk of the pod's own. Block
  # storage (a cloud disk, Ceph RBD, a local volume), never NFS or another network file
  # system: SQLite's locks and its log's shared memory are not safe there, and a store that
  # two hosts think they hold is corrupted. The default storage class is used; set
  # storageClassName to one of block storage if the default is not.
  volumeClaimTemplates:
    - metadata:
        name: data
      spec:
        accessModes: ["ReadWriteOnce"]
        resources:
          requests:
            storage: 5Gi
