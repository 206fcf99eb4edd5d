# trot on Docker Compose: one coordinator (its store on a named volume, a health check that
# is `trot health`, its HTTP port serving Prometheus metrics and the dashboard) and workers
# that wait for it to be healthy. TLS and both tokens come from Compose secrets
# (deploy/README.md, "Docker Compose"): the coordinator listens on its network beyond
# loopback, so it must have them. Each service is given only the files it needs.
#
#   deploy/container/build.sh      # runs cargo build --release first, unless TROT_BINARY=PATH
#   trot certs --out certs --server-name coordinator --server-name localhost --server-name 127.0.0.1
#   sudo deploy/compose/install-secrets.sh certs     # what the containers need, into ./secrets
#   docker-compose -p trot -f deploy/compose/compose.yaml up -d --scale worker=3
#
# Settings from the environment: TROT_IMAGE (trot:latest), TROT_PORT (the gRPC port on the
# host's loopback only: 50051), TROT_HTTP_PORT (the HTTP port, metrics and dashboard, on the
# host's loopback only: 9090), TROT_SECRETS (the folder install-secrets.sh filled: ./secrets
# beside this file), TROT_WORKER_SLOTS (1), TROT_LEASE_TIMEOUT (10 s).
version: "3.8"

x-trot: &trot
  image: ${TROT_IMAGE:-trot:latest}
  # SIGTERM drains (the coordinator within --grace, a worker within its --grace); Compose
  # kills only after this.
  stop_grace_period: 20s
  read_only: true

services:
  coordinator:
    <<: *trot
    command:
      - coordinator
      - --listen=0.0.0.0:50051
      # Metrics (/metrics) and the dashboard: TLS with the same certificate, and the client
      # token on everything but the dashboard's page (docs/operations.md).
      - --http-listen=0.0.0.0:9090
      - --data=/data
      - --tls-cert=/run/secrets/server.pem
      - --tls-key=/run/secrets/server-key.pem
      - --worker-token-file=/run/secrets/worker-token
      - --client-token-file=/run/secrets/client-token
      - --lease-timeout=${TROT_LEASE_TIMEOUT:-10}
      - --grace=10
    volumes:
      - trot-data:/data
    ports:
      - "127.0.0.1:${TROT_PORT:-50051}:50051"
      - "127.0.0.1:${TROT_HTTP_PORT:-9090}:9090"
    # Its certificate and key, both tokens (it checks them) and the CA (its health check
    # dials itself through it); never the CA's key or the client certificate's.
    secrets: [ca.pem, server.pem, server-key.pem, worker-token, client-token]
    healthcheck:
      test: ["CMD", "/trot", "health", "--coordinator=https://localhost:50051", "--tls-ca=/run/secrets/ca.pem", "--timeout=2"]
      interval: 2s
      timeout: 5s
      retries: 30
      start_period: 2s
    restart: unless-stopped

  worker:
    <<: *trot
    command:
      - worker
      - --coordinator=https://coordinator:50051
      - --tls-ca=/run/secrets/ca.pem
      - --token-file=/run/secrets/worker-token
      - --slots=${TROT_WORKER_SLOTS:-1}
      - --grace=10
    # The bundle cache lives in /data (XDG_CACHE_HOME), here a worker's own memory: workers
    # need no shared disk, and a worker that starts again fetches its bundles again.
    tmpfs:
      - /data:uid=10001,gid=10001,mode=0700
    # The CA that signed the coordinator's certificate, and the worker token: nothing else.
    secrets: [ca.pem, worker-token]
    depends_on:
      coordinator:
        condition: service_healthy
    deploy:
      replicas: 2
    restart: unless-stopped

volumes:
  trot-data:

secrets:
  ca.pem:
    file: ${TROT_SECRETS:-./secrets}/ca.pem
  server.pem:
    file: ${TROT_SECRETS:-./secrets}/server.pem
  server-key.pem:
    file: ${TROT_SECRETS:-./secrets}/server-key.pem
  worker-token:
    file: ${TROT_SECRETS:-./secrets}/worker-token
  client-token:
    file: ${TROT_SECRETS:-./secrets}/client-token
