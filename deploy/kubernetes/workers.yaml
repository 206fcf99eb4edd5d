# The workers: a Deployment of identical pods that dial the coordinator (they listen on no
# port), and a PodDisruptionBudget so that a node drain takes them a few at a time. KEDA sets
# the replica count (autoscaling/scaledobject.yaml); without KEDA, one worker runs until you
# `kubectl -n trot scale deployment trot-worker --replicas=N`.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: trot-worker
  namespace: trot
  labels:
    app.kubernetes.io/name: trot
    app.kubernetes.io/component: worker
spec:
  # No replicas field: the autoscaler owns the count, and applying this file again must not
  # reset it.
  selector:
    matchLabels:
      app.kubernetes.io/name: trot
      app.kubernetes.io/component: worker
  template:
    metadata:
      labels:
        app.kubernetes.io/name: trot
        app.kubernetes.io/component: worker
    spec:
      automountServiceAccountToken: false
      enableServiceLinks: false
      # Drain on SIGTERM: the worker takes no more tasks, finishes the episodes it runs within
      # --grace (60 s), hands back what is left and exits 0. An episode is capped at
      # --episode-timeout (60 s) of wall time, so the grace outlasts any episode, and the
      # kubelet waits past both before it kills.
      terminationGracePeriodSeconds: 90
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        fsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: worker
          # Named once for every container in kustomization.yaml's images.
          image: trot:latest
          imagePullPolicy: IfNotPresent
          args:
            - worker
            - --coordinator=https://trot-coordinator:50051
            - --tls-ca=/etc/trot/ca.pem
            - --token-file=/etc/trot/worker-token
            - --slots=2
            - --episode-timeout=60
            - --grace=60
          # No probes: a worker serves no port. It retries while the coordinator is away and
          # exits when it cannot work (an unusable cache), and is then restarted.
          resources:
            # One core per slot: each slot simulates one episode on its own thread.
            requests:
              cpu: "2"
              memory: 512Mi
            limits:
              memory: 2Gi
          securityContext:
            runAsNonRoot: true
            runAsUser: 10001
            runAsGroup: 10001
            readOnlyRootFilesystem: true
            allowPrivilegeEscalation: false
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            # The bundle cache (XDG_CACHE_HOME=/data/cache), the pod's own: workers need no
            # shared disk, and one that starts again fetches its bundles again.
            - name: cache
              mountPath: /data
            - name: secrets
              mountPath: /etc/trot
              readOnly: true
      volumes:
        - name: cache
          emptyDir:
            sizeLimit: 2Gi
        - name: secrets
          secret:
            secretName: trot-worker
            defaultMode: 0440
---
apiVersion: policy/v1
kind: PodDisruptionBudget
metadata:
  name: trot-worker
  namespace: trot
  labels:
    app.kubernetes.io/name: trot
    app.kubernetes.io/component: worker
spec:
  # A drain evicts at most a quarter of the workers at once (at least one); each drains as
  # on any SIGTERM, and the tasks it hands back go to the others.
  maxUnavailable: 25%
  unhealthyPodEvictionPolicy: AlwaysAllow
  selector:
    matchLabels:
      app.kubernetes.io/name: trot
      app.kubernetes.io/component: worker
