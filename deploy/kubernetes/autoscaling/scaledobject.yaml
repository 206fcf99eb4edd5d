# KEDA scales the workers on the coordinator's own count of the work it has: the candidates
# outstanding in unfinished runs (each run counts its candidates per round, M, from its
# creation to its end, so the count does not fall at each round's end), over the slots of
# one worker. KEDA asks the coordinator's external scaler on its probe port (plain text,
# no token: KEDA sends none), through the headless Service. `external-push`: the coordinator
# pushes "active" the moment a run is created, so workers start from zero at once.
#
# Needs KEDA 2.x installed (its CRDs); apply after the rest (deploy/kubernetes/README.md).
apiVersion: keda.sh/v1alpha1
kind: ScaledObject
metadata:
  name: trot-worker
  namespace: trot
spec:
  scaleTargetRef:
    apiVersion: apps/v1
    kind: Deployment
    name: trot-worker
  # No run, no worker; at most 16 workers (32 slots).
  minReplicaCount: 0
  maxReplicaCount: 16
  pollingInterval: 15
  # Wait this long after the last run ends before scaling to zero.
  cooldownPeriod: 120
  advanced:
    horizontalPodAutoscalerConfig:
      behavior:
        # Scale in slowly, one worker a minute: each one drains (finishes its episodes) as it
        # goes, and a new run soon after finds workers still there.
        scaleDown:
          stabilizationWindowSeconds: 120
          policies:
            - type: Pods
              value: 1
              periodSeconds: 60
  triggers:
    - type: external-push
      # The metric is the cluster's total; the autoscaler divides it by the target.
      metricType: AverageValue
      metadata:
        scalerAddress: trot-coordinator.trot.svc.cluster.local:50052
        # The slots of one worker: its --slots in workers.yaml. The target per worker.
        slotsPerWorker: "2"
        # The kind of worker this scales: the runs counted are those such workers serve
        # (another ScaledObject with simulator: pybullet, or robot: physical:NAME, scales those).
        simulator: rapier
